//! A minimal SVG canvas with one pair of linear axes.

use std::fmt::Write;

/// Data ranges and where the plot area sits on the page (pixels).
#[derive(Clone, Copy, Debug)]
pub struct Axes {
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub left_px: f64,
    pub top_px: f64,
    pub width_px: f64,
    pub height_px: f64,
}

impl Axes {
    pub fn px(&self, x: f64) -> f64 {
        self.left_px + (x - self.x_range.0) / (self.x_range.1 - self.x_range.0) * self.width_px
    }

    pub fn py(&self, y: f64) -> f64 {
        self.top_px + (self.y_range.1 - y) / (self.y_range.1 - self.y_range.0) * self.height_px
    }
}

/// Round tick positions covering `[min, max]` with about `count` steps of 1, 2 or 5 x 10^k.
pub fn nice_ticks(min: f64, max: f64, count: usize) -> Vec<f64> {
    let raw = (max - min) / count.max(1) as f64;
    if !(raw.is_finite() && raw > 0.0) {
        return vec![min];
    }
    let magnitude = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * magnitude);
    let first = (min / step).ceil() as i64;
    let last = (max / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// An SVG document under construction.
pub struct Svg {
    width_px: f64,
    height_px: f64,
    defs: String,
    body: String,
}

impl Svg {
    pub fn new(width_px: f64, height_px: f64) -> Self {
        Self {
            width_px,
            height_px,
            defs: String::new(),
            body: String::new(),
        }
    }

    pub fn defs(&mut self, text: &str) {
        self.defs.push_str(text);
    }

    pub fn raw(&mut self, text: &str) {
        self.body.push_str(text);
    }

    pub fn text(&mut self, x: f64, y: f64, anchor: &str, extra: &str, content: &str) {
        let _ = writeln!(
            self.body,
            r#"<text x="{x:.1}" y="{y:.1}" text-anchor="{anchor}" font-family="sans-serif" font-size="13" {extra}>{}</text>"#,
            escape(content)
        );
    }

    /// Frame, ticks, tick labels and axis titles.
    pub fn axes(&mut self, axes: &Axes, x_title: &str, y_title: &str) {
        let (l, t, w, h) = (axes.left_px, axes.top_px, axes.width_px, axes.height_px);
        let _ = writeln!(
            self.body,
            r#"<rect x="{l}" y="{t}" width="{w}" height="{h}" fill="none" stroke="black"/>"#
        );
        for x in nice_ticks(axes.x_range.0, axes.x_range.1, 8) {
            let px = axes.px(x);
            let _ = writeln!(
                self.body,
                r#"<line x1="{px:.1}" y1="{}" x2="{px:.1}" y2="{}" stroke="black"/>"#,
                t + h,
                t + h + 5.0
            );
            self.text(px, t + h + 19.0, "middle", "", &format_tick(x));
        }
        for y in nice_ticks(axes.y_range.0, axes.y_range.1, 8) {
            let py = axes.py(y);
            let _ = writeln!(
                self.body,
                r#"<line x1="{}" y1="{py:.1}" x2="{l}" y2="{py:.1}" stroke="black"/>"#,
                l - 5.0
            );
            self.text(l - 8.0, py + 4.0, "end", "", &format_tick(y));
        }
        self.text(l + w / 2.0, t + h + 40.0, "middle", "", x_title);
        let (cx, cy) = (l - 55.0, t + h / 2.0);
        self.text(
            cx,
            cy,
            "middle",
            &format!(r#"transform="rotate(-90 {cx} {cy})""#),
            y_title,
        );
    }

    pub fn finish(self) -> String {
        format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n<defs>{}</defs>\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n{}</svg>\n",
            self.defs,
            self.body,
            w = self.width_px,
            h = self.height_px
        )
    }
}

fn format_tick(x: f64) -> String {
    let text = format!("{x:.6}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".to_string()
    } else {
        text.to_string()
    }
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
