//! Raster drawing shared by the pictures: a small RGB canvas, the colour maps of the particle
//! fields, and the study's error-against-time plot.

pub mod canvas;
pub mod colormap;
pub mod plot;
