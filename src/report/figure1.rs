//! Figure 1 of the paper: trajectories of the peg over the workpiece, one panel per θ, with the
//! θ = 0 hole dotted. SVG (with labels) and PNG (the same drawing, no text).

use super::raster::{Canvas, Rgb};
use std::fmt::Write;

/// One panel: what to draw, in metres.
pub struct Panel {
    pub title: String,
    /// Workpiece polygons for this θ.
    pub workpiece: Vec<Vec<[f64; 2]>>,
    /// The θ = 0 hole's walls (drawn dotted).
    pub nominal: Vec<[[f64; 2]; 2]>,
    /// Peg outline at every step, first to last.
    pub pegs: Vec<[[f64; 2]; 4]>,
    /// Tip positions, first to last.
    pub tips: Vec<[f64; 2]>,
}

/// World window of every panel (metres): x, y ranges around the hole.
const WINDOW: [f64; 4] = [-0.009, 0.009, -0.022, 0.012];
const PANEL_PX: [f64; 2] = [360.0, 680.0];
const TITLE_PX: f64 = 36.0;

/// Top-left pixel of panel `i` in a grid of `columns` (its title strip above the drawing).
fn origin(i: usize, columns: usize) -> [f64; 2] {
    [(i % columns) as f64 * PANEL_PX[0], (i / columns) as f64 * (PANEL_PX[1] + TITLE_PX)]
}

fn to_px(p: [f64; 2], o: [f64; 2]) -> [f64; 2] {
    let [x0, x1, y0, y1] = WINDOW;
    let sx = PANEL_PX[0] / (x1 - x0);
    let sy = PANEL_PX[1] / (y1 - y0);
    [o[0] + (p[0] - x0) * sx, o[1] + TITLE_PX + (y1 - p[1]) * sy]
}

fn size(panels: usize, columns: usize) -> [f64; 2] {
    let columns = columns.clamp(1, panels.max(1));
    [PANEL_PX[0] * columns as f64, (PANEL_PX[1] + TITLE_PX) * panels.div_ceil(columns) as f64]
}

/// Step k of n: light to dark blue.
fn shade(k: usize, n: usize) -> Rgb {
    let f = if n > 1 { k as f64 / (n - 1) as f64 } else { 1.0 };
    let lerp = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    [lerp(170.0, 10.0), lerp(200.0, 50.0), lerp(255.0, 160.0)]
}

fn hex(c: Rgb) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

fn points(poly: &[[f64; 2]], o: [f64; 2]) -> String {
    poly.iter().map(|p| to_px(*p, o)).map(|[x, y]| format!("{x:.1},{y:.1}")).collect::<Vec<_>>().join(" ")
}

/// The panels in a grid of `columns`, as SVG.
pub fn figure1_svg(panels: &[Panel], columns: usize) -> String {
    let columns = columns.max(1);
    let [width, height] = size(panels.len(), columns);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n"
    );
    for (i, panel) in panels.iter().enumerate() {
        let o = origin(i, columns);
        let (x0, y0, w) = (o[0], o[1] + TITLE_PX, PANEL_PX[0]);
        let _ = writeln!(s, "<clipPath id=\"p{i}\"><rect x=\"{x0}\" y=\"{y0}\" width=\"{w}\" height=\"{}\"/></clipPath>", PANEL_PX[1]);
        let _ = writeln!(s, "<g clip-path=\"url(#p{i})\">");
        for poly in &panel.workpiece {
            let _ = writeln!(s, "<polygon points=\"{}\" fill=\"#b8b8b8\" stroke=\"#707070\" stroke-width=\"1\"/>", points(poly, o));
        }
        for [a, b] in &panel.nominal {
            let (a, b) = (to_px(*a, o), to_px(*b, o));
            let _ = writeln!(
                s,
                "<line x1=\"{:.1}\" y1=\"{:.1}\" x2=\"{:.1}\" y2=\"{:.1}\" stroke=\"black\" stroke-width=\"1.2\" stroke-dasharray=\"3 4\"/>",
                a[0], a[1], b[0], b[1]
            );
        }
        for (k, peg) in panel.pegs.iter().enumerate() {
            let _ = writeln!(
                s,
                "<polygon points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.2\"/>",
                points(peg, o),
                hex(shade(k, panel.pegs.len()))
            );
        }
        let _ = writeln!(s, "<polyline points=\"{}\" fill=\"none\" stroke=\"#d62728\" stroke-width=\"1.5\"/>", points(&panel.tips, o));
        let _ = writeln!(s, "</g>\n<rect x=\"{x0}\" y=\"{y0}\" width=\"{w}\" height=\"{}\" fill=\"none\" stroke=\"#444\"/>", PANEL_PX[1]);
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"12\">{}</text>",
            x0 + w / 2.0,
            o[1] + 24.0,
            super::svg::escape(&panel.title)
        );
    }
    s + "</svg>\n"
}

/// The same drawing as PNG (no text).
pub fn figure1_png(panels: &[Panel], columns: usize) -> Vec<u8> {
    let columns = columns.max(1);
    let [width, height] = size(panels.len(), columns);
    let mut canvas = Canvas::new(width as u32, height as u32, [255; 3]);
    for (i, panel) in panels.iter().enumerate() {
        let o = origin(i, columns);
        let (x0, y0) = (o[0], o[1] + TITLE_PX);
        canvas.clip(Some([x0, y0, x0 + PANEL_PX[0], y0 + PANEL_PX[1]]));
        for poly in &panel.workpiece {
            let px: Vec<[f64; 2]> = poly.iter().map(|p| to_px(*p, o)).collect();
            canvas.fill_polygon(&px, [184; 3]);
            canvas.outline(&px, 1.0, [112; 3]);
        }
        for [a, b] in &panel.nominal {
            canvas.dashed(to_px(*a, o), to_px(*b, o), 1.5, 3.0, 4.0, [0; 3]);
        }
        for (k, peg) in panel.pegs.iter().enumerate() {
            let px: Vec<[f64; 2]> = peg.iter().map(|p| to_px(*p, o)).collect();
            canvas.outline(&px, 1.2, shade(k, panel.pegs.len()));
        }
        for pair in panel.tips.windows(2) {
            canvas.line(to_px(pair[0], o), to_px(pair[1], o), 1.8, [214, 39, 40]);
        }
        canvas.clip(None);
        canvas.outline(&[[x0, y0], [x0 + PANEL_PX[0], y0], [x0 + PANEL_PX[0], y0 + PANEL_PX[1]], [x0, y0 + PANEL_PX[1]]], 1.0, [68; 3]);
    }
    canvas.to_png()
}
