//! A tiny rasteriser for the PNG versions of our figures: filled polygons and thick (optionally
//! dashed) lines on an RGB canvas, encoded with the `png` crate. Text goes only in the SVGs.

/// An RGB colour.
pub type Rgb = [u8; 3];

pub struct Canvas {
    pub width: u32,
    pub height: u32,
    pixels: Vec<Rgb>,
    /// Drawing is limited to [x0, x1) × [y0, y1) (pixels).
    clip: [i64; 4],
}

impl Canvas {
    pub fn new(width: u32, height: u32, background: Rgb) -> Canvas {
        Canvas { width, height, pixels: vec![background; (width * height) as usize], clip: [0, 0, i64::from(width), i64::from(height)] }
    }

    /// Limits drawing to a rectangle (clamped to the canvas); `None` lifts the limit.
    pub fn clip(&mut self, rect: Option<[f64; 4]>) {
        let full = [0, 0, i64::from(self.width), i64::from(self.height)];
        self.clip = match rect {
            Some([x0, y0, x1, y1]) => [x0.round() as i64, y0.round() as i64, x1.round() as i64, y1.round() as i64],
            None => full,
        };
        self.clip = [self.clip[0].max(0), self.clip[1].max(0), self.clip[2].min(full[2]), self.clip[3].min(full[3])];
    }

    fn set(&mut self, x: i64, y: i64, colour: Rgb) {
        let [x0, y0, x1, y1] = self.clip;
        if x >= x0 && y >= y0 && x < x1 && y < y1 {
            self.pixels[(y as u32 * self.width + x as u32) as usize] = colour;
        }
    }

    /// Fills a polygon (pixel coordinates) by the even-odd rule, sampling pixel centres.
    pub fn fill_polygon(&mut self, points: &[[f64; 2]], colour: Rgb) {
        let (y0, y1) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[1]), hi.max(p[1])));
        for y in (y0.floor().max(0.0) as i64)..=(y1.ceil().min(f64::from(self.height)) as i64) {
            let cy = y as f64 + 0.5;
            let mut xs: Vec<f64> = Vec::new();
            for i in 0..points.len() {
                let (a, b) = (points[i], points[(i + 1) % points.len()]);
                if (a[1] <= cy) != (b[1] <= cy) {
                    xs.push(a[0] + (cy - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks(2) {
                if let [l, r] = pair {
                    for x in (l - 0.5).ceil() as i64..=((r - 0.5).floor() as i64) {
                        self.set(x, y, colour);
                    }
                }
            }
        }
    }

    /// A line of `width` pixels from a to b.
    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], width: f64, colour: Rgb) {
        let r = width / 2.0;
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = (dx * dx + dy * dy).max(1e-12);
        let (x0, x1) = (a[0].min(b[0]) - r, a[0].max(b[0]) + r);
        let (y0, y1) = (a[1].min(b[1]) - r, a[1].max(b[1]) + r);
        for y in y0.floor() as i64..=y1.ceil() as i64 {
            for x in x0.floor() as i64..=x1.ceil() as i64 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = (((px - a[0]) * dx + (py - a[1]) * dy) / len2).clamp(0.0, 1.0);
                let (qx, qy) = (a[0] + t * dx - px, a[1] + t * dy - py);
                if qx * qx + qy * qy <= r * r {
                    self.set(x, y, colour);
                }
            }
        }
    }

    /// A dashed line: `dash` pixels drawn, `gap` skipped.
    pub fn dashed(&mut self, a: [f64; 2], b: [f64; 2], width: f64, dash: f64, gap: f64, colour: Rgb) {
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let mut s = 0.0;
        while s < len {
            let e = (s + dash).min(len);
            let at = |t: f64| [a[0] + (b[0] - a[0]) * t / len, a[1] + (b[1] - a[1]) * t / len];
            self.line(at(s), at(e), width, colour);
            s += dash + gap;
        }
    }

    /// A closed outline.
    pub fn outline(&mut self, points: &[[f64; 2]], width: f64, colour: Rgb) {
        for i in 0..points.len() {
            self.line(points[i], points[(i + 1) % points.len()], width, colour);
        }
    }

    /// PNG bytes.
    pub fn to_png(&self) -> Vec<u8> {
        let mut bytes = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut bytes, self.width, self.height);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header().expect("in-memory PNG header");
            let data: Vec<u8> = self.pixels.iter().flatten().copied().collect();
            writer.write_image_data(&data).expect("in-memory PNG data");
        }
        bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_filled_square_covers_its_pixels_and_encodes() {
        let mut c = Canvas::new(10, 10, [255; 3]);
        c.fill_polygon(&[[2.0, 2.0], [6.0, 2.0], [6.0, 6.0], [2.0, 6.0]], [0; 3]);
        let black = c.pixels.iter().filter(|p| **p == [0; 3]).count();
        assert_eq!(black, 16);
        let png = c.to_png();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
}
