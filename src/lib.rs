//! Drying-shrinkage cracking workbench: an SPH simulator of a concrete pile cross-section.
//!
//! [`solver`] is the physics core and depends on nothing around it. The other modules are the
//! thin layers a run passes through: [`preset`] (files → configuration), [`run`] (stepping and
//! observers), [`recording`] (Rerun), [`summary`] (JSON), [`progress`].

// Index loops over parallel per-particle arrays (structure of arrays) read better than zips.
#![allow(clippy::needless_range_loop)]

pub mod app;
pub mod batch;
pub mod canvas;
pub mod colormap;
pub mod export;
pub mod picture;
pub mod preset;
pub mod progress;
pub mod recording;
pub mod run;
pub mod solver;
pub mod study;
pub mod summary;
pub mod watch;
