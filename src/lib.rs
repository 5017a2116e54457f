//! Drying-shrinkage cracking workbench: an SPH simulator of a concrete pile cross-section
//! (docs/model.md).
//!
//! Data flows one way: preset → scene → solver → observers.
//!
//! - [`solver`]: the physics core, one [`solver::Simulation`] behind small modules named for
//!   the physics they hold. It depends on nothing around it.
//! - [`config`]: preset files → typed [`config::Scene`] → the solver's configuration.
//! - [`outputs`]: what watches a run ([`outputs::Observer`]): the Rerun recording, the JSON
//!   summary, CSV/VTK exports, the PNG picture, the progress bar.
//! - [`render`]: raster drawing and colour maps the pictures and the study's plot share.
//! - [`commands`]: what the command line runs: one run, `--watch`, `run-all`, `study`.

pub mod commands;
pub mod config;
pub mod outputs;
pub mod render;
pub mod solver;
