//! The study's plot: error against wall time on log–log axes, drawn on a [`Canvas`].

use super::canvas::Canvas;

/// One measured setting on the plot.
#[derive(Clone, Copy, Debug)]
pub struct Marker {
    /// Which panel (0 or 1).
    pub panel: usize,
    pub wall_s: f64,
    pub error_pct: f64,
    /// Index of its family of settings (its colour).
    pub family: usize,
    /// On the Pareto front: ringed and joined.
    pub pareto: bool,
}

/// Error against wall time, log–log, one panel per title; the Pareto front joined and ringed,
/// each family of settings in its own colour (at most eight).
pub fn error_against_time(titles: &[&str], families: &[&str], points: &[Marker]) -> (usize, usize, Vec<u8>) {
    const PW: usize = 520;
    const PH: usize = 380;
    const ML: usize = 70;
    const MT: usize = 50;
    const MB: usize = 60;
    const GAP: usize = 40;
    let n = titles.len().max(1);
    let (w, h) = (n * (ML + PW) + (n - 1) * GAP + 30, MT + PH + MB + 60);
    let mut c = Canvas::new(w, h);
    let colours: [[u8; 3]; 8] = [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
        [23, 190, 207],
    ];
    let black = [20, 20, 20];
    let grey = [215, 215, 215];
    for (k, title) in titles.iter().enumerate() {
        let left = ML + k * (PW + GAP + ML);
        let pts: Vec<&Marker> = points.iter().filter(|p| p.panel == k && p.wall_s > 0.0 && p.error_pct > 0.0).collect();
        if pts.is_empty() {
            continue;
        }
        let lg = |v: f64| v.log10();
        let (mut t0, mut t1, mut e0, mut e1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for p in &pts {
            t0 = t0.min(lg(p.wall_s));
            t1 = t1.max(lg(p.wall_s));
            e0 = e0.min(lg(p.error_pct));
            e1 = e1.max(lg(p.error_pct));
        }
        let (t0, t1, e0, e1) =
            (t0.floor(), t1.ceil().max(t0.floor() + 1.0), e0.floor(), e1.ceil().max(e0.floor() + 1.0));
        let to_px = |t: f64, e: f64| -> (i64, i64) {
            let x = left as f64 + (lg(t) - t0) / (t1 - t0) * PW as f64;
            let y = MT as f64 + (1.0 - (lg(e) - e0) / (e1 - e0)) * PH as f64;
            (x.round() as i64, y.round() as i64)
        };
        // Decade grid and labels.
        let mut d = t0;
        while d <= t1 + 1e-9 {
            let x = left as f64 + (d - t0) / (t1 - t0) * PW as f64;
            c.rect(x as i64, MT as i64, 1, PH as i64, grey);
            c.text(x as i64 - 12, (MT + PH + 8) as i64, 1, &decade_label(d), black);
            d += 1.0;
        }
        let mut d = e0;
        while d <= e1 + 1e-9 {
            let y = MT as f64 + (1.0 - (d - e0) / (e1 - e0)) * PH as f64;
            c.rect(left as i64, y as i64, PW as i64, 1, grey);
            c.text(left as i64 - 52, y as i64 - 4, 1, &decade_label(d), black);
            d += 1.0;
        }
        // Frame.
        c.rect(left as i64, MT as i64, PW as i64, 1, black);
        c.rect(left as i64, (MT + PH) as i64, PW as i64, 1, black);
        c.rect(left as i64, MT as i64, 1, PH as i64, black);
        c.rect((left + PW) as i64, MT as i64, 1, PH as i64 + 1, black);

        c.text(left as i64, 16, 2, title, black);
        c.text((left + PW / 2 - 44) as i64, (MT + PH + 24) as i64, 1, "wall time (s)", black);
        // Pareto front.
        let mut front: Vec<&&Marker> = pts.iter().filter(|p| p.pareto).collect();
        front.sort_by(|a, b| a.wall_s.total_cmp(&b.wall_s));
        for pair in front.windows(2) {
            c.line(to_px(pair[0].wall_s, pair[0].error_pct), to_px(pair[1].wall_s, pair[1].error_pct), black);
        }
        for p in &pts {
            let fam = p.family.min(colours.len() - 1);
            let (x, y) = to_px(p.wall_s, p.error_pct);
            c.rect(x - 4, y - 4, 9, 9, colours[fam]);
            if p.pareto {
                ring(&mut c, x, y, 8, black);
            }
        }
    }
    // Legend.
    let mut x = ML as i64;
    let y = (MT + PH + MB) as i64;
    for (fam, col) in families.iter().zip(colours) {
        c.rect(x, y, 10, 10, col);
        c.text(x + 14, y + 1, 1, fam, black);
        x += 14 + 8 * fam.len() as i64 + 20;
    }
    ring(&mut c, x + 5, y + 5, 8, black);
    c.text(x + 18, y + 1, 1, "Pareto front", black);
    (w, h, c.px)
}

fn ring(c: &mut Canvas, x: i64, y: i64, r: i64, col: [u8; 3]) {
    for k in 0..64 {
        let a = k as f64 / 64.0 * std::f64::consts::TAU;
        let b = (k + 1) as f64 / 64.0 * std::f64::consts::TAU;
        let p = |t: f64| (x + (r as f64 * t.cos()).round() as i64, y + (r as f64 * t.sin()).round() as i64);
        c.line(p(a), p(b), col);
    }
}

fn decade_label(d: f64) -> String {
    let v = 10f64.powf(d);
    if (0.001..10_000.0).contains(&v) {
        let s = format!("{v}");
        s
    } else {
        format!("1e{d:.0}")
    }
}

/// One mean with its interval on an error-bar panel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bar {
    /// Which series (its colour, and a small offset along x).
    pub series: usize,
    /// Position along x (0, 1, …: the family's schemes).
    pub x: usize,
    pub mean: f64,
    /// The interval's ends (equal to the mean where there is none).
    pub lo: f64,
    pub hi: f64,
}

/// One panel of the grid: a title, the x positions' labels and its bars.
#[derive(Clone, Debug, PartialEq)]
pub struct BarPanel {
    pub title: String,
    pub x_labels: Vec<String>,
    pub bars: Vec<Bar>,
    /// The least value the quantity can take (0 for a count, a length or an energy): the axis
    /// stops there, and an interval reaching below it is cut at the axis, drawn without its cap.
    pub floor: Option<f64>,
}

/// A bar panel's plotting box (pixels): width, height, left and top margins.
const PW: usize = 230;
const PH: usize = 150;
const ML: usize = 64;
const MT: usize = 30;
/// The series' colours, in turn.
const BAR_COLOURS: [[u8; 3]; 4] = [[31, 119, 180], [214, 39, 40], [44, 160, 44], [148, 103, 189]];

/// Panels of means with their intervals, `columns` to a row, each on its own y range (its
/// smallest and largest value written at the axis); a legend of the series below, ending in
/// `caption` (what the bars are).
pub fn error_bar_grid(columns: usize, panels: &[BarPanel], series: &[&str], caption: &str) -> (usize, usize, Vec<u8>) {
    const MB: usize = 34;
    const GAP: usize = 16;
    let (black, grey) = ([20, 20, 20], [215, 215, 215]);
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns);
    let (cw, ch) = (ML + PW + GAP, MT + PH + MB);
    let (w, h) = (columns * cw + GAP, rows * ch + 40);
    let mut c = Canvas::new(w, h);
    for (k, panel) in panels.iter().enumerate() {
        let (left, top) = ((k % columns) * cw + ML, (k / columns) * ch + MT);
        c.text(left as i64, top as i64 - 22, 1, &panel.title, black);
        c.rect(left as i64, top as i64, PW as i64, 1, black);
        c.rect(left as i64, (top + PH) as i64, PW as i64, 1, black);
        c.rect(left as i64, top as i64, 1, PH as i64, black);
        c.rect((left + PW) as i64, top as i64, 1, PH as i64 + 1, black);
        let slots = panel.x_labels.len().max(1);
        let slot_x = |x: usize, s: usize| {
            let centre = left as f64 + (x as f64 + 0.5) / slots as f64 * PW as f64;
            (centre + (s as f64 - 0.5 * (series.len().max(1) - 1) as f64) * 8.0).round() as i64
        };
        for (x, label) in panel.x_labels.iter().enumerate() {
            c.text(slot_x(x, 0) - 4 * label.len() as i64, (top + PH + 8) as i64, 1, label, black);
        }
        let values: Vec<f64> = panel.bars.iter().flat_map(|b| [b.lo, b.hi, b.mean]).filter(|v| v.is_finite()).collect();
        if values.is_empty() {
            continue;
        }
        let (mut y0, mut y1) =
            values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        if y1 - y0 <= 1e-12 * y1.abs().max(1e-300) {
            (y0, y1) = (y0 - 0.5 * y0.abs().max(1e-12), y1 + 0.5 * y1.abs().max(1e-12));
        }
        let pad = 0.08 * (y1 - y0);
        let (mut y0, y1) = (y0 - pad, y1 + pad);
        if let Some(floor) = panel.floor.filter(|f| *f < y1) {
            y0 = y0.max(floor);
        }
        let to_y = |v: f64| (top as f64 + (1.0 - (v.clamp(y0, y1) - y0) / (y1 - y0)) * PH as f64).round() as i64;
        for frac in [0.25, 0.5, 0.75] {
            c.rect(left as i64 + 1, (top as f64 + frac * PH as f64) as i64, PW as i64 - 1, 1, grey);
        }
        for (v, y) in [(y1, top as i64), (y0, (top + PH) as i64 - 8)] {
            c.text(left as i64 - 62, y, 1, &short_number(v), black);
        }
        for b in &panel.bars {
            let col = BAR_COLOURS[b.series % BAR_COLOURS.len()];
            let x = slot_x(b.x, b.series);
            let (ylo, yhi, ym) = (to_y(b.lo), to_y(b.hi), to_y(b.mean));
            c.rect(x, yhi.min(ylo), 1, (ylo - yhi).abs() + 1, col);
            c.rect(x - 3, yhi, 7, 1, col);
            if b.lo >= y0 {
                c.rect(x - 3, ylo, 7, 1, col);
            }
            c.rect(x - 3, ym - 3, 7, 7, col);
        }
    }
    let mut x = ML as i64;
    let y = (rows * ch + 12) as i64;
    for (k, name) in series.iter().enumerate() {
        c.rect(x, y, 10, 10, BAR_COLOURS[k % BAR_COLOURS.len()]);
        c.text(x + 14, y + 1, 1, name, black);
        x += 14 + 8 * name.len() as i64 + 24;
    }
    c.text(x, y + 1, 1, caption, black);
    (w, h, c.px)
}

/// A number in at most 7 characters.
fn short_number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.4}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The pixels of image row `y` in the first series' colour.
    fn bar_pixels(w: usize, px: &[u8], y: usize) -> usize {
        px[3 * w * y..3 * w * (y + 1)].chunks(3).filter(|p| *p == BAR_COLOURS[0]).count()
    }

    /// With a floor the axis stops at it and an interval reaching below is cut at the axis: the
    /// bar's stem reaches the panel's bottom line, with no cap there; without one the
    /// axis goes below the interval and the bar ends in its cap above the bottom.
    #[test]
    fn an_interval_below_the_floor_is_cut_at_the_axis() {
        let panel = |floor| BarPanel {
            title: "cracks".into(),
            x_labels: vec!["C1".into()],
            bars: vec![Bar { series: 0, x: 0, mean: 1.0, lo: -1.0, hi: 3.0 }],
            floor,
        };
        // The lowest image row the bar reaches, and its pixels there.
        let lowest = |floor| {
            let (w, _, px) = error_bar_grid(1, &[panel(floor)], &["defaults"], "");
            let y = (MT..=MT + PH).rev().find(|&y| bar_pixels(w, &px, y) > 0).expect("the bar is drawn");
            (y, bar_pixels(w, &px, y))
        };
        assert_eq!(lowest(Some(0.0)), (MT + PH, 1), "the stem alone, cut at the axis");
        let (y, pixels) = lowest(None);
        assert!(y < MT + PH && pixels == 7, "without a floor a capped end above the bottom: row {y}, {pixels} px");
    }
}
