//! The finite-element mesh as a VTK XML UnstructuredGrid (`.vtu`, ASCII) of ten-node
//! tetrahedra (VTK cell type 24, whose node order [`super::tet10`] follows), with point
//! fields and each element's region, for ParaView.

use super::body_mesh::BodyMesh;
use super::recovery::Voigt;
use std::fmt::Write;

/// A field at the mesh's nodes.
#[derive(Debug, Clone)]
pub enum NodeField {
    /// One number per node.
    Scalar(String, Vec<f64>),
    /// A symmetric tensor per node (Voigt order xx, yy, zz, yz, xz, xy), written as VTK's
    /// nine components.
    Tensor(String, Vec<Voigt>),
}

/// The `.vtu` text of `mesh` with `fields`; a cell array `region` is always included.
pub fn vtu_string(mesh: &BodyMesh, fields: &[NodeField]) -> String {
    let (n, m) = (mesh.nodes.len(), mesh.elements.len());
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" \
         byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\"{n}\" \
         NumberOfCells=\"{m}\">\n<Points>\n<DataArray type=\"Float64\" \
         NumberOfComponents=\"3\" format=\"ascii\">\n"
    );
    for x in &mesh.nodes {
        let _ = writeln!(s, "{:e} {:e} {:e}", x[0], x[1], x[2]);
    }
    s += "</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n";
    for e in &mesh.elements {
        for v in e {
            let _ = write!(s, "{v} ");
        }
        s.push('\n');
    }
    s += "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
    for k in 1..=m {
        let _ = write!(s, "{} ", 10 * k);
    }
    s += "\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
    s += &"24 ".repeat(m);
    s += "\n</DataArray>\n</Cells>\n<CellData Scalars=\"region\">\n\
          <DataArray type=\"Int32\" Name=\"region\" format=\"ascii\">\n";
    for r in &mesh.element_region {
        let _ = write!(s, "{r} ");
    }
    s += "\n</DataArray>\n</CellData>\n<PointData>\n";
    for f in fields {
        write_field(&mut s, f);
    }
    s += "</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
    s
}

fn write_field(s: &mut String, f: &NodeField) {
    match f {
        NodeField::Scalar(name, v) => {
            let _ = writeln!(
                s,
                "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
            );
            for x in v {
                let _ = write!(s, "{x:e} ");
            }
        }
        NodeField::Tensor(name, v) => {
            let _ = writeln!(
                s,
                "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"9\" format=\"ascii\">"
            );
            for t in v {
                let [xx, yy, zz, yz, xz, xy] = *t;
                let _ = writeln!(
                    s,
                    "{xx:e} {xy:e} {xz:e} {xy:e} {yy:e} {yz:e} {xz:e} {yz:e} {zz:e}"
                );
            }
        }
    }
    *s += "\n</DataArray>\n";
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::body_mesh::{build, level_radii, unit_ball};

    #[test]
    fn the_file_lists_every_node_and_element_once() {
        let (levels, regions) = level_radii(&[0.5, 1.0], 2);
        let mesh = build(&levels, &regions, &unit_ball()).unwrap();
        let field = NodeField::Scalar("demand".into(), vec![0.5; mesh.nodes.len()]);
        let s = vtu_string(&mesh, &[field]);
        assert!(s.contains(&format!("NumberOfPoints=\"{}\"", mesh.nodes.len())));
        let types = s
            .split("Name=\"types\"")
            .nth(1)
            .unwrap()
            .split("</DataArray>")
            .next()
            .unwrap();
        assert_eq!(types.matches("24").count(), mesh.elements.len());
        let last_offset = 10 * mesh.elements.len();
        assert!(
            s.contains(&format!(" {last_offset} \n")) || s.contains(&format!("{last_offset} \n"))
        );
        assert_eq!(s.matches("Name=\"demand\"").count(), 1);
    }
}
