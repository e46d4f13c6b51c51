//! Packings in and out: LAMMPS data files (`atom_style sphere`) and plain CSV.
//!
//! LAMMPS `atom_style sphere` Atoms lines are `id type diameter density x y z [ix iy iz]`;
//! the Velocities section is `id vx vy vz wx wy wz`. Types map to material indices (type − 1).
//! CSV columns: `x,y,z,radius,density,vx,vy,vz[,wx,wy,wz[,material[,mass]]]`, one header line;
//! numbers are written in the shortest form that reads back to the same bits, and the mass
//! column (when present) is taken as written, so a packing written and read is exact.

use super::particles::{Particles, Vec3};
use std::fmt::Write as _;
use std::path::Path;

/// A packing with its box (LAMMPS `xlo xhi` etc.; the bounding box for CSV).
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// The grains.
    pub particles: Particles,
    /// [lo, hi] per axis.
    pub bounds: [[f64; 2]; 3],
}

fn err(path: &Path, line: usize, msg: impl std::fmt::Display) -> String {
    format!("{}:{}: {msg}", path.display(), line)
}

/// Read a LAMMPS data file written with `atom_style sphere`.
pub fn read_lammps_data(path: &Path) -> Result<Packing, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut bounds = [[0.0; 2]; 3];
    let mut atoms: Vec<(u64, u16, f64, f64, Vec3)> = Vec::new();
    let mut vels: std::collections::HashMap<u64, (Vec3, Vec3)> = Default::default();
    let mut section = "";
    for (ln, raw) in text.lines().enumerate().skip(1) {
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let head = raw.trim();
        if head.starts_with("Atoms") || head.starts_with("Velocities") || head.starts_with("Masses")
        {
            section = if head.starts_with("Atoms") {
                "atoms"
            } else if head.starts_with("Velocities") {
                "vel"
            } else {
                "other"
            };
            continue;
        }
        if line.chars().next().is_some_and(|c| c.is_alphabetic()) {
            section = "other";
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        let num = |k: usize| -> Result<f64, String> {
            f.get(k)
                .ok_or_else(|| err(path, ln + 1, "too few columns"))?
                .parse::<f64>()
                .map_err(|e| err(path, ln + 1, e))
        };
        for (k, axis) in ["xlo xhi", "ylo yhi", "zlo zhi"].iter().enumerate() {
            if line.ends_with(axis) {
                bounds[k] = [num(0)?, num(1)?];
            }
        }
        match section {
            "atoms" => {
                if f.len() < 7 {
                    return Err(err(
                        path,
                        ln + 1,
                        "an atom_style sphere line needs id type diameter density x y z",
                    ));
                }
                let ty = num(1)? as u16;
                if ty == 0 {
                    return Err(err(path, ln + 1, "atom types start at 1"));
                }
                atoms.push((
                    num(0)? as u64,
                    ty - 1,
                    num(2)?,
                    num(3)?,
                    Vec3::new(num(4)?, num(5)?, num(6)?),
                ));
            }
            "vel" => {
                if f.len() < 7 {
                    return Err(err(
                        path,
                        ln + 1,
                        "a sphere Velocities line needs id vx vy vz wx wy wz",
                    ));
                }
                vels.insert(
                    num(0)? as u64,
                    (
                        Vec3::new(num(1)?, num(2)?, num(3)?),
                        Vec3::new(num(4)?, num(5)?, num(6)?),
                    ),
                );
            }
            _ => {}
        }
    }
    if atoms.is_empty() {
        return Err(format!(
            "{}: no Atoms section (atom_style sphere) found",
            path.display()
        ));
    }
    atoms.sort_by_key(|a| a.0);
    let mut p = Particles::default();
    for (id, ty, d, rho, x) in atoms {
        if !(d > 0.0 && rho > 0.0) {
            return Err(format!(
                "{}: atom {id} has a non-positive diameter or density",
                path.display()
            ));
        }
        p.push(x, 0.5 * d, rho, ty);
        if let Some((v, w)) = vels.get(&id) {
            let k = p.len() - 1;
            p.velocity[k] = *v;
            p.spin[k] = *w;
        }
    }
    Ok(Packing {
        particles: p,
        bounds,
    })
}

fn density(p: &Particles, i: usize) -> f64 {
    p.mass[i] / (4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3))
}

/// Write a LAMMPS data file (`atom_style sphere`, with Velocities).
pub fn lammps_data_string(pk: &Packing, title: &str) -> String {
    let p = &pk.particles;
    let ntypes = p.material.iter().copied().max().unwrap_or(0) as usize + 1;
    let mut s = format!("{title}\n\n{} atoms\n{ntypes} atom types\n\n", p.len());
    for (k, ax) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(
            s,
            "{:.17e} {:.17e} {ax}lo {ax}hi",
            pk.bounds[k][0], pk.bounds[k][1]
        );
    }
    s += "\nAtoms # sphere\n\n";
    for i in 0..p.len() {
        let x = p.position[i];
        let _ = writeln!(
            s,
            "{} {} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            p.material[i] + 1,
            2.0 * p.radius[i],
            density(p, i),
            x.x,
            x.y,
            x.z
        );
    }
    s += "\nVelocities\n\n";
    for i in 0..p.len() {
        let (v, w) = (p.velocity[i], p.spin[i]);
        let _ = writeln!(
            s,
            "{} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e} {:.17e}",
            i + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        );
    }
    s
}

/// CSV text of a packing.
pub fn csv_string(p: &Particles) -> String {
    let mut s = String::from("x,y,z,radius,density,vx,vy,vz,wx,wy,wz,material,mass\n");
    for i in 0..p.len() {
        let (x, v, w) = (p.position[i], p.velocity[i], p.spin[i]);
        let _ = writeln!(
            s,
            "{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e}",
            x.x,
            x.y,
            x.z,
            p.radius[i],
            density(p, i),
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z,
            p.material[i],
            p.mass[i]
        );
    }
    s
}

/// Read a CSV packing (see the module docs for columns).
pub fn read_csv(path: &Path) -> Result<Particles, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let mut p = Particles::default();
    for (ln, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let f: Result<Vec<f64>, _> = line.split(',').map(|c| c.trim().parse::<f64>()).collect();
        let f = f.map_err(|e| err(path, ln + 1, e))?;
        if f.len() < 8 {
            return Err(err(
                path,
                ln + 1,
                "needs at least x,y,z,radius,density,vx,vy,vz",
            ));
        }
        if !(f[3] > 0.0 && f[4] > 0.0) || f.iter().any(|x| !x.is_finite()) {
            return Err(err(
                path,
                ln + 1,
                "radius and density must be positive and every value finite",
            ));
        }
        let mat = f.get(11).copied().unwrap_or(0.0) as u16;
        p.push(Vec3::new(f[0], f[1], f[2]), f[3], f[4], mat);
        let k = p.len() - 1;
        p.velocity[k] = Vec3::new(f[5], f[6], f[7]);
        if f.len() >= 11 {
            p.spin[k] = Vec3::new(f[8], f[9], f[10]);
        }
        if let Some(&m) = f.get(12) {
            // the mass as written (density × volume would not give it back to the bit)
            if m <= 0.0 {
                return Err(err(path, ln + 1, "the mass must be positive"));
            }
            p.mass[k] = m;
        }
    }
    Ok(p)
}

/// A point array attached to a VTU snapshot.
#[derive(Debug, Clone)]
pub enum PointData {
    /// One number per grain.
    Scalar(String, Vec<f64>),
    /// One 3-vector per grain.
    Vector(String, Vec<Vec3>),
}

/// A VTK XML UnstructuredGrid (`.vtu`) of the grains as vertices, ASCII, for ParaView. Radius is
/// always included; `data` adds arrays (region, latitude, displacement…).
pub fn vtu_string(p: &Particles, data: &[PointData]) -> String {
    let n = p.len();
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n"
    );
    for x in &p.position {
        let _ = writeln!(s, "{:e} {:e} {:e}", x.x, x.y, x.z);
    }
    s += "</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
    for i in 0..n {
        let _ = write!(s, "{i} ");
    }
    s += "\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
    for i in 0..n {
        let _ = write!(s, "{} ", i + 1);
    }
    s += "\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
    for _ in 0..n {
        s += "1 ";
    }
    s += "\n</DataArray>\n</Cells>\n<PointData Scalars=\"radius\">\n<DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">\n";
    for r in &p.radius {
        let _ = write!(s, "{r:e} ");
    }
    s += "\n</DataArray>\n";
    for d in data {
        match d {
            PointData::Scalar(name, v) => {
                let _ = writeln!(
                    s,
                    "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
                );
                for x in v {
                    let _ = write!(s, "{x:e} ");
                }
            }
            PointData::Vector(name, v) => {
                let _ = writeln!(
                    s,
                    "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
                );
                for x in v {
                    let _ = write!(s, "{:e} {:e} {:e} ", x.x, x.y, x.z);
                }
            }
        }
        s += "\n</DataArray>\n";
    }
    s += "</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
    s
}
