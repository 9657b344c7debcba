//! Figure 2 of the paper: success rate and mean steps (successes only) against θ, one line per
//! policy, from the per-θ bins of every evaluated row. One SVG with a title, axes and a legend;
//! the PNG is rendered from it.

use super::svg::{Rgb, escape, hex, open};
use crate::eval::Tally;
use std::fmt::Write;

/// One line of the figure.
pub struct Series<'a> {
    pub label: String,
    pub colour: Rgb,
    /// Dashed, for rows past the palette's length (their colour repeats an earlier row's).
    pub dashed: bool,
    pub tally: &'a Tally,
}

/// Colours for rows without a published one (matplotlib's cycle, minus red and black, which the
/// paper uses for π^p_4(M2) and π^p_4(M1)).
pub const PALETTE: [Rgb; 8] =
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [148, 103, 189], [140, 86, 75], [227, 119, 194], [127, 127, 127], [23, 190, 207]];

/// "#rrggbb" → RGB (validated by the scenario check).
pub fn parse_colour(hex: &str) -> Rgb {
    let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).unwrap_or(0);
    [byte(1), byte(3), byte(5)]
}

const WIDTH: f64 = 1080.0;
const PLOT: [f64; 4] = [70.0, 50.0, 700.0, 300.0]; // left, top, width, height of each plot
const GAP: f64 = 60.0;

/// (plot index, value range) → pixel mapping for θ (metres) and a value.
fn to_px(plot: usize, theta: f64, value: f64, x_range: [f64; 2], y_range: [f64; 2]) -> [f64; 2] {
    let top = PLOT[1] + plot as f64 * (PLOT[3] + GAP);
    let x = PLOT[0] + (theta - x_range[0]) / (x_range[1] - x_range[0]) * PLOT[2];
    let y = top + PLOT[3] - (value - y_range[0]) / (y_range[1] - y_range[0]) * PLOT[3];
    [x, y]
}

/// Points of one series in one plot: success % (plot 0) or mean steps of successes (plot 1,
/// bins without a success are skipped).
fn points(series: &Series<'_>, plot: usize, x_range: [f64; 2], y_range: [f64; 2]) -> Vec<[f64; 2]> {
    series
        .tally
        .bins
        .iter()
        .filter(|b| b.episodes > 0 && (plot == 0 || b.success > 0))
        .map(|b| {
            let value = if plot == 0 { 100.0 * f64::from(b.success) / f64::from(b.episodes) } else { b.mean_steps_success };
            to_px(plot, (b.low + b.high) / 2.0, value, x_range, y_range)
        })
        .collect()
}

fn ranges(series: &[Series<'_>], step_cap: u32) -> ([f64; 2], [[f64; 2]; 2]) {
    let bins = &series[0].tally.bins;
    let x = [bins.first().map_or(0.0, |b| b.low), bins.last().map_or(1.0, |b| b.high)];
    (x, [[0.0, 100.0], [0.0, f64::from(step_cap)]])
}

/// An axis value: whole numbers without decimals, others with one.
fn tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-9 { format!("{v:.0}") } else { format!("{v:.1}") }
}

fn dash(series: &Series<'_>) -> &'static str {
    if series.dashed { " stroke-dasharray=\"6 3\"" } else { "" }
}

pub fn figure2_svg(series: &[Series<'_>], step_cap: u32) -> String {
    let height = PLOT[1] + 2.0 * PLOT[3] + GAP + 50.0;
    let (x_range, y_ranges) = ranges(series, step_cap);
    let mut s = open(WIDTH, height);
    let episodes = series.first().map_or(0, |first| first.tally.episodes);
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"24\" font-size=\"15\">Figure 2: success rate and mean steps against the hole's position θ ({episodes} episodes per row)</text>",
        PLOT[0]
    );
    for (plot, (y_range, title)) in y_ranges.iter().zip(["success rate (%)", "mean steps of successes"]).enumerate() {
        let top = PLOT[1] + plot as f64 * (PLOT[3] + GAP);
        let _ =
            writeln!(s, "<rect x=\"{}\" y=\"{top}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444\"/>", PLOT[0], PLOT[2], PLOT[3]);
        let _ = writeln!(
            s,
            "<text x=\"18\" y=\"{}\" transform=\"rotate(-90 18 {})\" text-anchor=\"middle\">{title}</text>",
            top + PLOT[3] / 2.0,
            top + PLOT[3] / 2.0
        );
        for k in 0..=4 {
            let v = y_range[0] + (y_range[1] - y_range[0]) * f64::from(k) / 4.0;
            let [_, y] = to_px(plot, x_range[0], v, x_range, *y_range);
            let _ = writeln!(
                s,
                "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
                PLOT[0],
                PLOT[0] + PLOT[2],
                PLOT[0] - 6.0,
                y + 4.0,
                tick(v)
            );
        }
        for k in 0..=8 {
            let theta = x_range[0] + (x_range[1] - x_range[0]) * f64::from(k) / 8.0;
            let [x, y] = to_px(plot, theta, y_range[0], x_range, *y_range);
            let _ = writeln!(s, "<text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{:.1}</text>", y + 16.0, theta * 1e3);
        }
        for series in series {
            let pts: Vec<String> = points(series, plot, x_range, *y_range).iter().map(|[x, y]| format!("{x:.1},{y:.1}")).collect();
            let _ = writeln!(
                s,
                "<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.8\"{}/>",
                pts.join(" "),
                hex(series.colour),
                dash(series)
            );
        }
    }
    let _ = writeln!(s, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">θ (mm)</text>", PLOT[0] + PLOT[2] / 2.0, height - 8.0);
    for (i, series) in series.iter().enumerate() {
        let y = PLOT[1] + 10.0 + 20.0 * i as f64;
        let x = PLOT[0] + PLOT[2] + 16.0;
        let _ = writeln!(
            s,
            "<line x1=\"{x}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{}\" stroke-width=\"3\"{}/><text x=\"{}\" y=\"{}\">{}</text>",
            x + 22.0,
            hex(series.colour),
            dash(series),
            x + 28.0,
            y + 4.0,
            escape(&series.label)
        );
    }
    s + "</svg>\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn row_names_with_markup_do_not_break_the_svg() {
        let tally = Tally::new(&[], &[-2.0, 0.0, 2.0]);
        let series = [Series { label: "a<b>&c".into(), colour: PALETTE[0], dashed: false, tally: &tally }];
        let svg = figure2_svg(&series, 50);
        assert!(svg.contains(">a&lt;b&gt;&amp;c</text>"), "{svg}");
        assert!(!svg.contains("a<b>"), "raw markup in the file");
    }
}
