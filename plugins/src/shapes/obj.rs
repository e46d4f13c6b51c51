//! Wavefront OBJ triangle meshes: `v x y z` vertices and `f i j k ...` faces (1-based or
//! negative relative indices, `i/t/n` forms accepted, polygons split into fans); every other
//! statement is ignored. Errors name the file and the line.

use super::polyhedron::V3;
use std::path::Path;

/// Vertices and triangles (0-based vertex indices).
pub type Triangles = (Vec<V3>, Vec<[u32; 3]>);

/// The vertices and triangles of the OBJ file `path`, or an error naming the file and line.
pub fn read_obj(path: &Path) -> Result<Triangles, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read the mesh {}: {e}", path.display()))?;
    parse_obj(&text).map_err(|(line, m)| match line {
        0 => format!("{}: {m}", path.display()),
        _ => format!("{} line {line}: {m}", path.display()),
    })
}

/// [`read_obj`] on text; errors carry the 1-based line number (0: the file as a whole).
pub fn parse_obj(text: &str) -> Result<Triangles, (usize, String)> {
    let (mut vertices, mut faces) = (Vec::new(), Vec::new());
    for (k, line) in text.lines().enumerate() {
        let line_no = k + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => vertices.push(vertex(words).map_err(|m| (line_no, m))?),
            Some("f") => {
                let corners = words
                    .map(|w| corner(w, vertices.len()))
                    .collect::<Result<Vec<u32>, String>>()
                    .map_err(|m| (line_no, m))?;
                if corners.len() < 3 {
                    return Err((
                        line_no,
                        format!("a face needs 3 vertices, got {}", corners.len()),
                    ));
                }
                faces.extend(
                    (1..corners.len() - 1).map(|j| [corners[0], corners[j], corners[j + 1]]),
                );
            }
            _ => {}
        }
    }
    if faces.is_empty() {
        return Err((0, "no faces (`f` lines) in the mesh".into()));
    }
    Ok((vertices, faces))
}

fn vertex<'a>(words: impl Iterator<Item = &'a str>) -> Result<V3, String> {
    let xyz: Vec<f64> = words
        .take(3)
        .map(|w| {
            w.parse::<f64>()
                .map_err(|_| format!("`{w}` is not a number"))
        })
        .collect::<Result<_, _>>()?;
    match xyz[..] {
        [x, y, z] if xyz.iter().all(|c| c.is_finite()) => Ok([x, y, z]),
        [_, _, _] => Err("a vertex coordinate is not finite".into()),
        _ => Err(format!("a vertex needs x y z, got {} number(s)", xyz.len())),
    }
}

/// The 0-based vertex of a face corner `i`, `i/t`, `i//n` or `i/t/n`, with negative `i`
/// counted back from the last vertex read.
fn corner(word: &str, known: usize) -> Result<u32, String> {
    let head = word.split('/').next().unwrap_or("");
    let i: i64 = head
        .parse()
        .map_err(|_| format!("`{word}` is not a vertex index"))?;
    let index = if i < 0 { known as i64 + i } else { i - 1 };
    if i == 0 || index < 0 || index >= known as i64 {
        return Err(format!(
            "vertex index {i} is outside 1..={known} (the vertices read so far)"
        ));
    }
    Ok(index as u32)
}

/// The mesh as OBJ text (1-based indices), with `comment` lines at the top.
pub fn obj_text(vertices: &[V3], faces: &[[u32; 3]], comment: &str) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for line in comment.lines() {
        let _ = writeln!(s, "# {line}");
    }
    for v in vertices {
        let _ = writeln!(s, "v {:.9} {:.9} {:.9}", v[0], v[1], v[2]);
    }
    for f in faces {
        let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faces_fans_and_index_forms() {
        let text = "# a unit square pyramid\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\n\
                    vn 0 0 1\nf 4/1/1 3//1 2 1\nf 1 2 5\nf -4 -3 -1\ns off\nf 3 4 5\nf 4 1 5\n";
        let (v, f) = parse_obj(text).unwrap();
        assert_eq!(v.len(), 5);
        assert_eq!(
            f,
            vec![
                [3, 2, 1],
                [3, 1, 0],
                [0, 1, 4],
                [1, 2, 4],
                [2, 3, 4],
                [3, 0, 4]
            ]
        );
        let back = parse_obj(&obj_text(&v, &f, "round trip")).unwrap();
        assert_eq!(back, (v, f));
    }

    #[test]
    fn bad_lines_are_named() {
        for (text, line, needle) in [
            ("v 0 0\nf 1 1 1\n", 1, "needs x y z"),
            ("v 0 0 x\n", 1, "not a number"),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "outside 1..=3"),
            ("v 0 0 0\nv 1 0 0\nf 1 2\n", 3, "needs 3 vertices"),
            ("v 0 0 0\n", 0, "no faces"),
        ] {
            let (at, m) = parse_obj(text).unwrap_err();
            assert_eq!(at, line, "{text:?}: {m}");
            assert!(m.contains(needle), "{text:?}: {m}");
        }
    }
}
