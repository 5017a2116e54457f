//! Unit conversions, named so that no bare factor stands in the code. The solver works in SI
//! units; presets and outputs speak mm, MPa, GPa and days.

/// Seconds in a day (drying times are given in days).
pub const SECONDS_PER_DAY: f64 = 86_400.0;
/// Metres per millimetre (preset lengths).
pub const M_PER_MM: f64 = 1e-3;
/// Millimetres per metre (output lengths).
pub const MM_PER_M: f64 = 1e3;
/// Pascals per megapascal (strengths).
pub const PA_PER_MPA: f64 = 1e6;
/// Megapascals per pascal (output stresses).
pub const MPA_PER_PA: f64 = 1e-6;
/// Pascals per gigapascal (moduli).
pub const PA_PER_GPA: f64 = 1e9;
/// Metres per micrometre (crack openings).
pub const M_PER_UM: f64 = 1e-6;
/// Micrometres per metre (output crack openings and displacements).
pub const UM_PER_M: f64 = 1e6;
