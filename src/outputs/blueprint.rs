//! The recording's default layout (docs/model.md §14): the particle views side by side, all
//! with the same visual bounds so the disk is drawn at one size, one plot per unit of the
//! metric series, and the log.
//!
//! Rerun 0.36's Rust blueprint builder has no setter for a 2D view's visual bounds, so the
//! layout is built with it, captured in memory, and the bounds are added to the same
//! blueprint store under each view's own path before the whole is sent.

use anyhow::{Context, Result};
use rerun::blueprint::{
    BlueprintActivation, ContainerLike, Horizontal, Spatial2DView, Tabs, TextLogView, TimeSeriesView, Vertical,
};
use rerun::external::re_log_types::{BlueprintActivationCommand, EntityPath, LogMsg};
use rerun::external::re_sdk_types::blueprint::archetypes::VisualBounds2D;
use rerun::external::re_sdk_types::datatypes::{Range1D, Range2D};
use rerun::{RecordingStream, RecordingStreamBuilder};

use super::recording::APPLICATION_ID;

/// What the layout shows.
#[derive(Clone, Copy, Debug)]
pub struct Layout {
    /// The scene computes stresses (a stress view and the solver plots).
    pub with_stress: bool,
    /// The scene computes cracks (a damage-and-cracks view and the crack plots).
    pub with_cracks: bool,
    /// The scene ages or creeps (the plot of its moduli and strength).
    pub with_time_dependence: bool,
    /// The scene draws a scattered strength (a view of its flaws, docs/model.md §7.7).
    pub with_flaws: bool,
    /// Half the side of the square every 2D view shows, centred on the disk (mm).
    pub half_extent_mm: f64,
}

/// One metric plot: a title and the `/stats` series it holds (all in one unit).
struct Plot {
    title: &'static str,
    series: &'static [&'static str],
    /// Which scenes show it.
    needs: Needs,
}

/// The effect a plot's series need.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Needs {
    Always,
    Stress,
    Cracks,
    TimeDependence,
}

/// The plots, one per unit, so that no series is flattened by another's scale.
const PLOTS: &[Plot] = &[
    Plot {
        title: "Humidity (fraction)",
        series: &["/stats/mean_humidity", "/stats/environment_humidity"],
        needs: Needs::Always,
    },
    Plot {
        title: "Failed and damaged fraction",
        series: &["/stats/failed_fraction", "/stats/damaged_fraction", "/stats/cracked_fraction"],
        needs: Needs::Cracks,
    },
    Plot { title: "Dissipated energy (J/m)", series: &["/stats/dissipated_energy_j_per_m"], needs: Needs::Cracks },
    Plot { title: "Cracks (count)", series: &["/stats/crack_count", "/stats/dominant_cracks"], needs: Needs::Cracks },
    Plot {
        title: "Crack length (mm)",
        series: &["/stats/crack_length_mm", "/stats/crack_spanning_tree_mm"],
        needs: Needs::Cracks,
    },
    Plot {
        title: "Crack width (µm)",
        series: &["/stats/crack_width_mean_um", "/stats/crack_width_max_um"],
        needs: Needs::Cracks,
    },
    Plot {
        title: "Crack directions (share)",
        series: &["/stats/radial_surface_share", "/stats/lattice_axis_share"],
        needs: Needs::Cracks,
    },
    Plot {
        title: "Max principal and axial stress (MPa)",
        series: &["/stats/max_principal_stress_mpa", "/stats/max_axial_stress_mpa"],
        needs: Needs::Stress,
    },
    Plot {
        title: "Age and creep: over the 28-day value",
        series: &["/stats/ageing/youngs_factor", "/stats/ageing/strength_factor", "/stats/modulus_factor"],
        needs: Needs::TimeDependence,
    },
    Plot { title: "Equilibria per step", series: &["/stats/mechanics/equilibria"], needs: Needs::Stress },
    Plot { title: "Solver iterations per step", series: &["/stats/mechanics/iterations"], needs: Needs::Stress },
    Plot { title: "Worst relative residual", series: &["/stats/mechanics/worst_residual"], needs: Needs::Stress },
];

/// A 2D view as a container entry, with the blueprint path its properties go under.
fn spatial(name: &str, contents: &[&str]) -> (ContainerLike, EntityPath) {
    let view: ContainerLike = Spatial2DView::new(name).with_origin("/").with_contents(contents.iter().copied()).into();
    let path = match &view {
        ContainerLike::View(v) => v.blueprint_path(),
        _ => unreachable!("a view converts to ContainerLike::View"),
    };
    (view, path)
}

/// The default layout as blueprint messages, built once per recording and sent to each of its
/// streams.
pub struct DefaultBlueprint {
    msgs: Vec<LogMsg>,
    activation: BlueprintActivationCommand,
}

impl DefaultBlueprint {
    /// Sends the layout to `rec` (as the default blueprint, not forced on a viewer that has
    /// one of its own).
    pub fn send(&self, rec: &RecordingStream) {
        rec.send_blueprint(self.msgs.clone(), self.activation.clone());
    }
}

/// The layout as blueprint messages, with the visual bounds of every 2D view.
pub fn build(layout: Layout) -> Result<DefaultBlueprint> {
    let mut bounded = Vec::new();
    let mut add = |name: &str, contents: &[&str]| {
        let (view, path) = spatial(name, contents);
        bounded.push(path);
        view
    };
    let mut views = vec![add("Humidity", &["/sim/particles", "/sim/aggregates"])];
    if layout.with_cracks {
        views.push(add("Damage and cracks", &["/sim/phase_map", "/sim/aggregates", "/sim/damage", "/sim/cracks"]));
    }
    let mut tabs = Vec::new();
    if layout.with_stress {
        tabs.push(add("Max principal stress", &["/sim/stress_map", "/sim/aggregates"]));
    }
    tabs.push(add("Phases", &["/sim/phase_map", "/sim/aggregates"]));
    if layout.with_flaws {
        tabs.push(add("Strength (flaws)", &["/sim/strength_map", "/sim/aggregates", "/sim/cracks"]));
    }
    views.push(if tabs.len() == 1 { tabs.remove(0) } else { Tabs::new(tabs).into() });
    let plots: Vec<ContainerLike> = PLOTS
        .iter()
        .filter(|p| match p.needs {
            Needs::Always => true,
            Needs::Stress => layout.with_stress,
            Needs::Cracks => layout.with_cracks,
            Needs::TimeDependence => layout.with_time_dependence,
        })
        .map(|p| TimeSeriesView::new(p.title).with_origin("/stats").with_contents(p.series.iter().copied()).into())
        .collect();
    let below = Horizontal::new([
        Tabs::new(plots).into(),
        TextLogView::new("Log").with_origin("/log").with_contents(["/log/**"]).into(),
    ]);
    let blueprint = rerun::blueprint::Blueprint::new(
        Vertical::new([Horizontal::new(views).into(), below.into()]).with_row_shares([0.65, 0.35]),
    );

    // The builder's messages, captured from a stream in memory.
    let (capture, storage) = RecordingStreamBuilder::new(APPLICATION_ID).memory()?;
    blueprint.send(&capture, BlueprintActivation { make_active: false, make_default: true })?;
    let mut activation = None;
    let mut msgs = Vec::new();
    let mut blueprint_id = None;
    for msg in storage.take() {
        match msg {
            LogMsg::BlueprintActivationCommand(command) => activation = Some(command),
            LogMsg::SetStoreInfo(ref info) if info.info.store_id.is_blueprint() => {
                blueprint_id = Some(info.info.store_id.clone());
                msgs.push(msg);
            }
            _ if msg.store_id().is_blueprint() => msgs.push(msg),
            _ => {}
        }
    }
    let blueprint_id = blueprint_id.context("the blueprint builder sent no store info")?;
    let activation = activation.context("the blueprint builder sent no activation")?;

    // The visual bounds, in the same blueprint store.
    let (extra, extra_storage) = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_id(blueprint_id.recording_id().clone())
        .blueprint()
        .memory()?;
    extra.set_time_sequence("blueprint", 0);
    let e = layout.half_extent_mm;
    let bounds = VisualBounds2D::new(Range2D { x_range: Range1D([-e, e]), y_range: Range1D([-e, e]) });
    for path in &bounded {
        extra.log(path.join(&EntityPath::from_single_string("VisualBounds2D")), &bounds)?;
    }
    msgs.extend(extra_storage.take().into_iter().filter(|m| !matches!(m, LogMsg::SetStoreInfo(_))));
    Ok(DefaultBlueprint { msgs, activation })
}
