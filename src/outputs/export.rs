//! `--export DIR`: the particle fields of every recorded step as CSV and as VTK XML polydata
//! (`.vtp`, float arrays base64-encoded) with a `.pvd` time series for ParaView.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use base64::Engine as _;

use super::atomic::write_atomically;
use super::{Observer, RunOutcome};
use crate::solver::units::{MM_PER_M, MPA_PER_PA, SECONDS_PER_DAY, UM_PER_M};
use crate::solver::{Simulation, StepMetrics};

/// One particle field as exported: a name and a value per real particle.
struct Field {
    name: &'static str,
    values: Vec<f64>,
}

/// The fields of the current state: phase and humidity always; damage, the intact strength, the
/// fracture energy dissipated (J/m² of a one-particle band: G_f once cracked through), the
/// crack band's opening (µm, infinite once cracked through: docs/model.md §7.8), displacements
/// (µm) and stresses (MPa) when the scene computes them.
fn fields(sim: &Simulation) -> Vec<Field> {
    let mut out = vec![
        Field { name: "phase", values: sim.phases().iter().map(|&p| p as u8 as f64).collect() },
        Field { name: "humidity", values: sim.humidity().to_vec() },
    ];
    if let Some(d) = sim.damage() {
        out.push(Field { name: "damage", values: d.iter().map(|&v| v as f64).collect() });
    }
    if let Some(values) = super::intact_strength_mpa(sim) {
        out.push(Field { name: "tensile_strength_mpa", values });
    }
    if let Some(values) = sim.dissipated_energy_j_per_m2() {
        out.push(Field { name: "dissipated_energy_j_per_m2", values });
    }
    if let Some(w) = sim.crack_openings_m() {
        out.push(Field { name: "crack_opening_um", values: w.iter().map(|w| w * UM_PER_M).collect() });
    }
    if let Some(m) = sim.mechanics() {
        let u = m.displacement();
        for (k, name) in ["displacement_x_um", "displacement_y_um"].into_iter().enumerate() {
            out.push(Field { name, values: u.iter().map(|v| v[k] * UM_PER_M).collect() });
        }
        let s = m.stress();
        for (k, name) in ["stress_xx_mpa", "stress_yy_mpa", "stress_xy_mpa"].into_iter().enumerate() {
            out.push(Field { name, values: s.iter().map(|v| v[k] * MPA_PER_PA).collect() });
        }
        // The axial stress: plane strain's held axis, or generalised plane strain's (docs/model.md §6.1).
        out.push(Field { name: "stress_zz_mpa", values: m.stress_zz().iter().map(|v| v * MPA_PER_PA).collect() });
        out.push(Field {
            name: "max_principal_mpa",
            values: m.max_principal_stress().iter().map(|v| v * MPA_PER_PA).collect(),
        });
    }
    out
}

/// Writes CSV and VTK files of each recorded step into a directory.
pub struct ExportObserver {
    dir: PathBuf,
    stem: String,
    /// (time in days, file name) of each written `.vtp`.
    series: Vec<(f64, String)>,
}

impl ExportObserver {
    /// Files are named `<stem>_step<NNNNNN>.{csv,vtp}` and `<stem>.pvd`.
    pub fn new(dir: PathBuf, stem: String, force: bool) -> Result<Self> {
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("--export {}: cannot create the directory", dir.display()))?;
        let pvd = dir.join(format!("{stem}.pvd"));
        if pvd.exists() && !force {
            anyhow::bail!("--export {}: {} exists; pass --force to replace the export", dir.display(), pvd.display());
        }
        Ok(ExportObserver { dir, stem, series: Vec::new() })
    }

    fn write_pvd(&self) -> Result<()> {
        let mut xml = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" byte_order=\"LittleEndian\">\n  <Collection>\n");
        for (t, file) in &self.series {
            let _ = writeln!(xml, "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{file}\"/>");
        }
        xml.push_str("  </Collection>\n</VTKFile>\n");
        write_atomically(&self.dir.join(format!("{}.pvd", self.stem)), xml.as_bytes())
    }
}

/// CSV text of one state: x and y in mm, then the fields.
pub fn csv(sim: &Simulation) -> String {
    let p = sim.particles();
    let f = fields(sim);
    let mut out = String::from("x_mm,y_mm");
    for field in &f {
        out.push(',');
        out.push_str(field.name);
    }
    out.push('\n');
    for i in 0..p.n_real {
        let _ = write!(out, "{},{}", p.x[i] * MM_PER_M, p.y[i] * MM_PER_M);
        for field in &f {
            let _ = write!(out, ",{}", field.values[i]);
        }
        out.push('\n');
    }
    out
}

/// VTK XML PolyData of one state: points (mm, z = 0) as vertices, fields as point data.
pub fn vtp(sim: &Simulation, time_days: f64) -> String {
    let p = sim.particles();
    let n = p.n_real;
    let b64 = |bytes: &[u8]| {
        // VTK's inline binary: a UInt32 byte count, then the data, base64 together.
        let mut block = (bytes.len() as u32).to_le_bytes().to_vec();
        block.extend_from_slice(bytes);
        base64::engine::general_purpose::STANDARD.encode(block)
    };
    let f32s = |v: &mut dyn Iterator<Item = f64>| v.flat_map(|x| (x as f32).to_le_bytes()).collect::<Vec<u8>>();
    let points = f32s(&mut (0..n).flat_map(|i| [p.x[i] * MM_PER_M, p.y[i] * MM_PER_M, 0.0]));
    let connectivity: Vec<u8> = (0..n as i32).flat_map(|i| i.to_le_bytes()).collect();
    let offsets: Vec<u8> = (1..=n as i32).flat_map(|i| i.to_le_bytes()).collect();
    let mut xml = String::new();
    let _ = write!(
        xml,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt32\">\n  <PolyData>\n    <FieldData>\n      <DataArray type=\"Float64\" Name=\"TimeDays\" NumberOfTuples=\"1\" format=\"ascii\">{time_days}</DataArray>\n    </FieldData>\n    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n      <PointData Scalars=\"humidity\">\n"
    );
    for field in fields(sim) {
        let data = f32s(&mut field.values.iter().copied());
        let _ = writeln!(
            xml,
            "        <DataArray type=\"Float32\" Name=\"{}\" format=\"binary\">{}</DataArray>",
            field.name,
            b64(&data)
        );
    }
    let _ = write!(
        xml,
        "      </PointData>\n      <Points>\n        <DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"binary\">{}</DataArray>\n      </Points>\n      <Verts>\n        <DataArray type=\"Int32\" Name=\"connectivity\" format=\"binary\">{}</DataArray>\n        <DataArray type=\"Int32\" Name=\"offsets\" format=\"binary\">{}</DataArray>\n      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n",
        b64(&points),
        b64(&connectivity),
        b64(&offsets)
    );
    xml
}

impl Observer for ExportObserver {
    fn record(&mut self, sim: &Simulation, metrics: &StepMetrics) -> Result<()> {
        let base = format!("{}_step{:06}", self.stem, metrics.step);
        write_atomically(&self.dir.join(format!("{base}.csv")), csv(sim).as_bytes())?;
        let days = metrics.sim_time_s / SECONDS_PER_DAY;
        write_atomically(&self.dir.join(format!("{base}.vtp")), vtp(sim, days).as_bytes())?;
        self.series.push((days, format!("{base}.vtp")));
        // Rewritten every step, so an interrupted run still leaves a valid series.
        self.write_pvd()
    }

    fn finish(&mut self, _sim: &Simulation, _outcome: &RunOutcome) -> Result<()> {
        self.write_pvd()
    }
}
