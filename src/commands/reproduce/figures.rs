//! The seed's figures remade from a study's files: the humidity fields of each family at the
//! kept days (its Figures 3–6), the crack patterns of the schemes at day 28 on one panel (its
//! Figures 7–10), and the trends with their intervals. Each composes the tiles the runs wrote
//! (`outputs::snapshots`), so a resumed study draws the same figures.

use std::path::Path;

use anyhow::{Context, Result};

use super::records::Family;
use super::report::{Study, TREND_METRICS};
use super::{Physics, Plan, RunId, FIGURE_DAYS, TILE_PX};
use crate::outputs::picture::write_png;
use crate::render::canvas::Canvas;
use crate::render::plot::{error_bar_grid, Bar, BarPanel};

const BLACK: [u8; 3] = [20, 20, 20];
const LABEL_W: usize = 56;
const HEAD: usize = 44;
const GAP: usize = 6;

/// An RGB PNG read back (the tiles the runs wrote).
pub fn read_png(path: &Path) -> Result<(usize, usize, Vec<u8>)> {
    let file = std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut reader = png::Decoder::new(std::io::BufReader::new(file)).read_info()?;
    let mut buf = vec![0; reader.output_buffer_size().context("PNG too large")?];
    let info = reader.next_frame(&mut buf)?;
    if info.color_type != png::ColorType::Rgb || info.bit_depth != png::BitDepth::Eight {
        anyhow::bail!("{}: not an 8-bit RGB picture", path.display());
    }
    buf.truncate(info.buffer_size());
    Ok((info.width as usize, info.height as usize, buf))
}

fn blit(canvas: &mut Canvas, (w, h, px): &(usize, usize, Vec<u8>), left: usize, top: usize) {
    for y in 0..*h {
        for x in 0..*w {
            let k = (y * w + x) * 3;
            canvas.set((left + x) as i64, (top + y) as i64, [px[k], px[k + 1], px[k + 2]]);
        }
    }
}

/// The physics whose runs the field figures show: the defaults where they were run.
fn shown_physics(plan: &Plan) -> Physics {
    if plan.physics.contains(&Physics::Defaults) {
        Physics::Defaults
    } else {
        plan.physics[0]
    }
}

/// `text`, then the plan's `--set` values where it has any (a study under
/// `--set cracks.band_cell_mm=2` is not the defaults).
fn with_settings(plan: &Plan, text: &str) -> String {
    match plan.settings() {
        Some(sets) => format!("{text}; {sets}"),
        None => text.to_string(),
    }
}

/// What the field figures' titles name the runs by: the physics, and the `--set` values.
fn runs_label(plan: &Plan, physics: Physics) -> String {
    with_settings(plan, physics.name())
}

/// The trends legend's closing words: what a bar is, and the `--set` values (the legend names
/// the physics, one colour each).
fn trends_caption(plan: &Plan) -> String {
    with_settings(plan, "mean and 95 % interval over the seeds (cut at zero, no cap there)")
}

/// Writes `figures/humidity_<family>.png`, `figures/cracks.png` and `figures/trends.png`
/// (the field figures from each scheme's first seed).
pub fn write_all(plan: &Plan, study: &Study, out_dir: &Path) -> Result<()> {
    let dir = out_dir.join("figures");
    std::fs::create_dir_all(&dir)?;
    let physics = shown_physics(plan);
    let seed = plan.seeds[0];
    let label = runs_label(plan, physics);
    let run_of = |scheme: &str| RunId { physics, scheme: scheme.to_string(), seed };
    let finished = |scheme: &str| super::finished(&run_of(scheme), out_dir);
    // Humidity at the kept days, one family per figure, one scheme per row.
    for family in Family::ALL {
        let schemes: Vec<&String> =
            plan.schemes.iter().filter(|s| Family::of(s) == Some(family) && finished(s)).collect();
        if schemes.is_empty() {
            continue;
        }
        let width = LABEL_W + FIGURE_DAYS.len() * (TILE_PX + GAP);
        let height = HEAD + schemes.len() * (TILE_PX + GAP) + 24;
        let mut canvas = Canvas::new(width, height);
        let title = format!("Family {}: humidity ({}, seed {seed}, {label})", family.letter(), family.parameter().1);
        canvas.text(8, 8, 1, &ascii(&title), BLACK);
        for (k, day) in FIGURE_DAYS.iter().enumerate() {
            canvas.text(
                (LABEL_W + k * (TILE_PX + GAP) + TILE_PX / 2 - 24) as i64,
                26,
                1,
                &format!("day {day:.0}"),
                BLACK,
            );
        }
        for (row, scheme) in schemes.iter().enumerate() {
            let top = HEAD + row * (TILE_PX + GAP);
            canvas.text(8, (top + TILE_PX / 2) as i64, 2, scheme, BLACK);
            let strip = read_png(&run_of(scheme).snapshots(out_dir).humidity_png())?;
            blit(&mut canvas, &strip, LABEL_W, top);
        }
        canvas.text(
            8,
            (height - 16) as i64,
            1,
            "relative humidity: yellow = initial, dark blue = the surface's",
            BLACK,
        );
        write_png(&dir.join(format!("humidity_{}.png", family.letter())), &canvas.px, width, height)?;
    }
    // The crack patterns at the end: a row per family, a column per scheme number.
    let columns = 4;
    let width = LABEL_W + columns * (TILE_PX + GAP);
    let height = HEAD + Family::ALL.len() * (TILE_PX + GAP + 14) + 24;
    let mut canvas = Canvas::new(width, height);
    canvas.text(8, 8, 1, &ascii(&format!("Crack patterns at day 28 (seed {seed}, {label})")), BLACK);
    let mut any = false;
    for (row, family) in Family::ALL.iter().enumerate() {
        let top = HEAD + row * (TILE_PX + GAP + 14);
        canvas.text(8, (top + TILE_PX / 2) as i64, 2, family.letter(), BLACK);
        for scheme in plan.schemes.iter().filter(|s| Family::of(s) == Some(*family) && finished(s)) {
            let Some(col) = scheme[1..].parse::<usize>().ok().filter(|c| (1..=columns).contains(c)) else { continue };
            let left = LABEL_W + (col - 1) * (TILE_PX + GAP);
            canvas.text(left as i64, top as i64, 1, scheme, BLACK);
            blit(&mut canvas, &read_png(&run_of(scheme).snapshots(out_dir).cracks_png())?, left, top + 12);
            any = true;
        }
    }
    canvas.text(
        8,
        (height - 16) as i64,
        1,
        "red: damage > 0.5; dark lines: crack skeleton; grey mortar, orange ITZ, dark aggregate",
        BLACK,
    );
    if any {
        write_png(&dir.join("cracks.png"), &canvas.px, width, height)?;
    }
    // The trends: one panel per metric and family, one colour per physics.
    let mut panels = Vec::new();
    for metric in TREND_METRICS {
        for family in Family::ALL {
            let schemes: Vec<&String> = plan.schemes.iter().filter(|s| Family::of(s) == Some(family)).collect();
            if schemes.is_empty() {
                continue;
            }
            let mut bars = Vec::new();
            for (s, &p) in plan.physics.iter().enumerate() {
                for (x, scheme) in schemes.iter().enumerate() {
                    let row = study.schemes.iter().find(|r| r.physics == p && &&r.scheme == scheme);
                    if let Some(i) = row.and_then(|r| r.stat(metric)) {
                        let scale = metric.display_scale();
                        let (lo, hi) = i.bounds.unwrap_or((i.mean, i.mean));
                        bars.push(Bar { series: s, x, mean: i.mean * scale, lo: lo * scale, hi: hi * scale });
                    }
                }
            }
            panels.push(BarPanel {
                title: ascii(&format!("{}: {}", family.letter(), metric.label())),
                x_labels: schemes.iter().map(|s| s.to_string()).collect(),
                bars,
                // Every trend metric is a share, a count, a length, an energy or a humidity:
                // none is below zero, though a Student interval over few seeds may reach there.
                floor: Some(0.0),
            });
        }
    }
    let names: Vec<&str> = plan.physics.iter().map(|p| p.name()).collect();
    let columns = Family::ALL.iter().filter(|f| plan.schemes.iter().any(|s| Family::of(s) == Some(**f))).count();
    let (w, h, px) = error_bar_grid(columns, &panels, &names, &ascii(&trends_caption(plan)));
    write_png(&dir.join("trends.png"), &px, w, h)
}

/// The 8×8 font has ASCII only: µ, α, ², … written out.
fn ascii(text: &str) -> String {
    text.replace('µ', "u").replace('α', "alpha").replace('²', "2").replace('·', ".")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A study under `--set` names its settings in the figures' titles, the defaults only theirs.
    #[test]
    fn the_figures_name_the_studys_settings() {
        let mut plan = Plan {
            schemes: vec!["D1".into()],
            seeds: vec![1],
            physics: vec![Physics::Defaults],
            sets: Vec::new(),
            record_every: 10,
        };
        assert_eq!(runs_label(&plan, Physics::Defaults), "defaults");
        plan.sets = vec!["cracks.band_cell_mm=2".into()];
        assert_eq!(runs_label(&plan, Physics::Defaults), "defaults; cracks.band_cell_mm=2");
        assert_eq!(
            trends_caption(&plan),
            "mean and 95 % interval over the seeds (cut at zero, no cap there); cracks.band_cell_mm=2"
        );
        plan.sets.clear();
        assert_eq!(trends_caption(&plan), "mean and 95 % interval over the seeds (cut at zero, no cap there)");
    }
}
