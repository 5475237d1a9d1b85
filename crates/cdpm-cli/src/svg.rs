//! A small hand-written SVG line plot (the demo's figure, like the paper's Figs. 7–8).

/// How a line is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stroke {
    Solid,
    Dashed,
    Dotted,
    /// Wide and pale, drawn under the others (a reference such as the ground truth).
    Wide,
}

impl Stroke {
    /// SVG attributes: width, dashes, opacity.
    fn attributes(self) -> &'static str {
        match self {
            Stroke::Solid => " stroke-width=\"1.2\"",
            Stroke::Dashed => " stroke-width=\"1.4\" stroke-dasharray=\"7,4\"",
            Stroke::Dotted => " stroke-width=\"1.8\" stroke-dasharray=\"1.5,3\"",
            Stroke::Wide => " stroke-width=\"4\" stroke-opacity=\"0.25\"",
        }
    }
}

/// One line of a plot.
pub struct Series<'a> {
    pub label: &'a str,
    pub colour: &'a str,
    pub stroke: Stroke,
    /// (t, value); NaN values break the line.
    pub points: Vec<(f64, f64)>,
}

/// One panel: a title (drawn above its plot area), a y-axis label and its series.
pub struct Panel<'a> {
    pub title: String,
    pub y_label: String,
    pub series: Vec<Series<'a>>,
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn nice_ticks(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / n as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + 1e-9 * span && out.len() < 50 {
        out.push(t);
        t += step;
    }
    out
}

/// Panels stacked vertically, sharing the time axis.
pub fn plot(title: &str, x_label: &str, panels: &[Panel]) -> String {
    let h = TOP + panels.len() as f64 * PANEL_HEIGHT + 10.0;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{h}\" \
         viewBox=\"0 0 {WIDTH} {h}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
        WIDTH / 2.0,
        esc(title)
    );
    let time = time_range(panels);
    for (k, p) in panels.iter().enumerate() {
        let top = TOP + k as f64 * PANEL_HEIGHT;
        let frame = Frame {
            x0: LEFT,
            x1: WIDTH - RIGHT,
            y0: top + TITLE,
            y1: top + PANEL_HEIGHT - BOTTOM,
            t: time,
            v: value_range(p),
        };
        axes(&mut s, &frame, x_label, p);
        for (j, se) in p.series.iter().enumerate() {
            line(&mut s, &frame, j, se);
        }
    }
    s.push_str("</svg>\n");
    s
}

const WIDTH: f64 = 900.0;
const PANEL_HEIGHT: f64 = 250.0;
/// Room above each plot area for its title, so that the title never covers a curve.
const TITLE: f64 = 26.0;
/// Margins around each panel's plot area.
const LEFT: f64 = 70.0;
const RIGHT: f64 = 150.0;
const TOP: f64 = 40.0;
const BOTTOM: f64 = 45.0;

/// A panel's plot area (pixels) and the ranges it shows.
struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    t: (f64, f64),
    v: (f64, f64),
}

impl Frame {
    fn sx(&self, t: f64) -> f64 {
        self.x0 + (t - self.t.0) / (self.t.1 - self.t.0) * (self.x1 - self.x0)
    }
    fn sy(&self, v: f64) -> f64 {
        self.y1 - (v - self.v.0) / (self.v.1 - self.v.0) * (self.y1 - self.y0)
    }
}

/// The finite time range of all panels ((0, 1) if there is none).
fn time_range(panels: &[Panel]) -> (f64, f64) {
    let (mut t0, mut t1) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in panels {
        for se in &p.series {
            for &(t, _) in &se.points {
                if t.is_finite() {
                    t0 = t0.min(t);
                    t1 = t1.max(t);
                }
            }
        }
    }
    if t0.partial_cmp(&t1) != Some(std::cmp::Ordering::Less) {
        (0.0, 1.0)
    } else {
        (t0, t1)
    }
}

/// A panel's finite value range, padded by 5 % (2 wide around a constant).
fn value_range(p: &Panel) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for se in &p.series {
        for &(_, v) in &se.points {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        lo = if lo.is_finite() { lo - 1.0 } else { 0.0 };
        hi = lo + 2.0;
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// A panel's frame, grid, tick labels, axis labels and title.
fn axes(s: &mut String, f: &Frame, x_label: &str, p: &Panel) {
    let (x0, x1, y0, y1) = (f.x0, f.x1, f.y0, f.y1);
    s.push_str(&format!(
        "<rect x=\"{x0}\" y=\"{y0}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444\"/>\n",
        x1 - x0,
        y1 - y0
    ));
    for v in nice_ticks(f.v.0, f.v.1, 6) {
        let y = f.sy(v);
        s.push_str(&format!(
            "<line x1=\"{x0}\" x2=\"{x1}\" y1=\"{y:.1}\" y2=\"{y:.1}\" stroke=\"#ddd\"/>\
             <text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>\n",
            x0 - 5.0,
            y + 4.0,
            trim(v)
        ));
    }
    for v in nice_ticks(f.t.0, f.t.1, 8) {
        let x = f.sx(v);
        s.push_str(&format!(
            "<line x1=\"{x:.1}\" x2=\"{x:.1}\" y1=\"{y0}\" y2=\"{y1}\" stroke=\"#eee\"/>\
             <text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n",
            y1 + 15.0,
            trim(v)
        ));
    }
    s.push_str(&format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n\
         <text transform=\"translate({},{}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n\
         <text x=\"{}\" y=\"{}\" font-weight=\"bold\">{}</text>\n",
        (x0 + x1) / 2.0,
        y1 + 32.0,
        esc(x_label),
        x0 - 50.0,
        (y0 + y1) / 2.0,
        esc(&p.y_label),
        x0,
        y0 - 8.0,
        esc(&p.title)
    ));
}

/// Series `j` of a panel: its line and its legend entry.
fn line(s: &mut String, f: &Frame, j: usize, se: &Series) {
    let mut d = String::new();
    let mut pen_down = false;
    // At most ~2000 points per line: enough for the eye, small files.
    let stride = (se.points.len() / 2000).max(1);
    for &(t, v) in se.points.iter().step_by(stride) {
        if t.is_finite() && v.is_finite() {
            d.push_str(&format!(
                "{}{:.1},{:.1} ",
                if pen_down { "L" } else { "M" },
                f.sx(t),
                f.sy(v)
            ));
            pen_down = true;
        } else {
            pen_down = false;
        }
    }
    let style = se.stroke.attributes();
    s.push_str(&format!(
        "<path d=\"{}\" fill=\"none\" stroke=\"{}\"{style}/>\n",
        d.trim_end(),
        se.colour
    ));
    let ly = f.y0 + 15.0 + 18.0 * j as f64;
    s.push_str(&format!(
        "<line x1=\"{}\" x2=\"{}\" y1=\"{ly}\" y2=\"{ly}\" stroke=\"{}\"{style}/>\
         <text x=\"{}\" y=\"{}\">{}</text>\n",
        f.x1 + 10.0,
        f.x1 + 35.0,
        se.colour,
        f.x1 + 40.0,
        ly + 4.0,
        esc(se.label)
    ));
}

/// `v` to three decimals without trailing zeros (`-0` as `0`): SVG coordinates and labels.
pub(crate) fn trim(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn well_formed() {
        let svg = plot(
            "t <1>",
            "time [s]",
            &[Panel {
                title: "x".into(),
                y_label: "x [m]".into(),
                series: vec![Series {
                    label: "truth",
                    colour: "black",
                    stroke: Stroke::Solid,
                    points: vec![(0.0, 1.0), (1.0, f64::NAN), (2.0, 3.0)],
                }],
            }],
        );
        assert!(svg.starts_with("<svg") && svg.ends_with("</svg>\n"));
        assert!(svg.contains("t &lt;1&gt;"));
        assert_eq!(svg.matches("<path").count(), 1);
    }
}
