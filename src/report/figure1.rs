//! Figure 1 of the paper: trajectories of the peg over the workpiece, one panel per (row, θ),
//! with the θ = 0 hole dashed. One SVG with a title, millimetre axes on every panel and a legend;
//! the PNG is rendered from it.

use super::svg::{Rgb, escape, hex, open};
use std::fmt::Write;

/// One panel: what to draw, in metres.
pub struct Panel {
    pub title: String,
    /// Workpiece polygons for this θ.
    pub workpiece: Vec<Vec<[f64; 2]>>,
    /// The θ = 0 hole's walls (drawn dashed).
    pub nominal: Vec<[[f64; 2]; 2]>,
    /// Peg outline at every step, first to last.
    pub pegs: Vec<[[f64; 2]; 4]>,
    /// Tip positions, first to last.
    pub tips: Vec<[f64; 2]>,
}

/// World window of every panel (metres): x, y ranges around the hole.
const WINDOW: [f64; 4] = [-0.009, 0.009, -0.022, 0.012];
/// The drawing area of a panel, in pixels.
const PANEL_PX: [f64; 2] = [360.0, 680.0];
/// Around each drawing: its title above, y ticks to the left, x ticks below, a gap to the right.
const TITLE_PX: f64 = 30.0;
const LEFT_PX: f64 = 44.0;
const BOTTOM_PX: f64 = 40.0;
const RIGHT_PX: f64 = 16.0;
/// The figure's title and legend above every panel.
const HEADER_PX: f64 = 56.0;
const TIP: Rgb = [214, 39, 40];

fn cell() -> [f64; 2] {
    [LEFT_PX + PANEL_PX[0] + RIGHT_PX, TITLE_PX + PANEL_PX[1] + BOTTOM_PX]
}

/// Top-left pixel of panel `i`'s drawing area in a grid of `columns`.
fn origin(i: usize, columns: usize) -> [f64; 2] {
    let [w, h] = cell();
    [(i % columns) as f64 * w + LEFT_PX, HEADER_PX + (i / columns) as f64 * h + TITLE_PX]
}

fn to_px(p: [f64; 2], o: [f64; 2]) -> [f64; 2] {
    let [x0, x1, y0, y1] = WINDOW;
    [o[0] + (p[0] - x0) / (x1 - x0) * PANEL_PX[0], o[1] + (y1 - p[1]) / (y1 - y0) * PANEL_PX[1]]
}

fn size(panels: usize, columns: usize) -> [f64; 2] {
    let columns = columns.clamp(1, panels.max(1));
    let [w, h] = cell();
    [w * columns as f64, HEADER_PX + h * panels.div_ceil(columns).max(1) as f64]
}

/// Step k of n: light to dark blue.
fn shade(k: usize, n: usize) -> Rgb {
    let f = if n > 1 { k as f64 / (n - 1) as f64 } else { 1.0 };
    let lerp = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    [lerp(170.0, 10.0), lerp(200.0, 50.0), lerp(255.0, 160.0)]
}

fn points(poly: &[[f64; 2]], o: [f64; 2]) -> String {
    poly.iter().map(|p| to_px(*p, o)).map(|[x, y]| format!("{x:.1},{y:.1}")).collect::<Vec<_>>().join(" ")
}

/// Millimetre ticks every 3 mm on x and every 5 mm on y, with the axes' names.
fn axes(s: &mut String, o: [f64; 2]) {
    let [x0, x1, y0, y1] = WINDOW;
    let (bottom, left) = (o[1] + PANEL_PX[1], o[0]);
    for mm in ((x0 * 1e3).ceil() as i32..=(x1 * 1e3).floor() as i32).filter(|mm| mm % 3 == 0) {
        let [x, _] = to_px([f64::from(mm) * 1e-3, y0], o);
        let _ = writeln!(
            s,
            "<line x1=\"{x:.1}\" y1=\"{bottom}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#444\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\" font-size=\"11\">{mm}</text>",
            bottom + 4.0,
            bottom + 16.0
        );
    }
    for mm in ((y0 * 1e3).ceil() as i32..=(y1 * 1e3).floor() as i32).filter(|mm| mm % 5 == 0) {
        let [_, y] = to_px([x0, f64::from(mm) * 1e-3], o);
        let _ = writeln!(
            s,
            "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{left}\" y2=\"{y:.1}\" stroke=\"#444\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\" font-size=\"11\">{mm}</text>",
            left - 4.0,
            left - 6.0,
            y + 4.0
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\" font-size=\"11\">x (mm)</text>",
        left + PANEL_PX[0] / 2.0,
        bottom + 32.0
    );
    let (lx, ly) = (left - 32.0, o[1] + PANEL_PX[1] / 2.0);
    let _ = writeln!(
        s,
        "<text x=\"{lx}\" y=\"{ly}\" transform=\"rotate(-90 {lx} {ly})\" text-anchor=\"middle\" font-size=\"11\">y (mm)</text>"
    );
}

/// The title and, beside it, what each mark means.
fn header(s: &mut String, width: f64) {
    let _ = writeln!(
        s,
        "<text x=\"12\" y=\"22\" font-size=\"15\">Figure 1: the peg's pose after every step, over the workpiece at the true θ</text>"
    );
    let y = 44.0;
    let mut x = 12.0;
    let _ = writeln!(
        s,
        "<rect x=\"{x}\" y=\"{}\" width=\"14\" height=\"10\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"/>",
        y - 9.0,
        hex(shade(0, 2))
    );
    let _ = writeln!(
        s,
        "<rect x=\"{}\" y=\"{}\" width=\"14\" height=\"10\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"/>",
        x + 18.0,
        y - 9.0,
        hex(shade(1, 2))
    );
    x += 38.0;
    let _ = writeln!(s, "<text x=\"{x}\" y=\"{y}\">peg, first step → last</text>");
    x += 150.0;
    let _ = writeln!(
        s,
        "<line x1=\"{x}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{}\" stroke-width=\"2\"/>",
        y - 4.0,
        x + 24.0,
        y - 4.0,
        hex(TIP)
    );
    let _ = writeln!(s, "<text x=\"{}\" y=\"{y}\">tip path</text>", x + 30.0);
    x += 96.0;
    let _ = writeln!(
        s,
        "<line x1=\"{x}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\" stroke-width=\"1.2\" stroke-dasharray=\"3 4\"/>",
        y - 4.0,
        x + 24.0,
        y - 4.0
    );
    let _ = writeln!(s, "<text x=\"{}\" y=\"{y}\">hole at θ = 0</text>", x + 30.0);
    x += 126.0;
    let _ = writeln!(s, "<rect x=\"{x}\" y=\"{}\" width=\"14\" height=\"10\" fill=\"#b8b8b8\" stroke=\"#707070\"/>", y - 9.0);
    if x + 150.0 < width {
        let _ = writeln!(s, "<text x=\"{}\" y=\"{y}\">workpiece at the true θ</text>", x + 20.0);
    } else {
        let _ = writeln!(s, "<text x=\"{}\" y=\"{y}\">workpiece</text>", x + 20.0);
    }
}

/// The panels in a grid of `columns`, as SVG.
pub fn figure1_svg(panels: &[Panel], columns: usize) -> String {
    let columns = columns.max(1);
    let [width, height] = size(panels.len(), columns);
    let mut s = open(width, height);
    header(&mut s, width);
    for (i, panel) in panels.iter().enumerate() {
        let o = origin(i, columns);
        let [w, h] = PANEL_PX;
        let _ = writeln!(s, "<clipPath id=\"p{i}\"><rect x=\"{}\" y=\"{}\" width=\"{w}\" height=\"{h}\"/></clipPath>", o[0], o[1]);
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
        let _ = writeln!(s, "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"/>", points(&panel.tips, o), hex(TIP));
        let _ = writeln!(s, "</g>\n<rect x=\"{}\" y=\"{}\" width=\"{w}\" height=\"{h}\" fill=\"none\" stroke=\"#444\"/>", o[0], o[1]);
        axes(&mut s, o);
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"11\">{}</text>",
            o[0] + w / 2.0,
            o[1] - 10.0,
            escape(&panel.title)
        );
    }
    s + "</svg>\n"
}
