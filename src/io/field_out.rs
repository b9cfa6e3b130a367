//! Writing a solved field: JSON (geometry, phase, kinds, V and the stored log W) and NumPy
//! `.npy` arrays.

use std::io::Write;

use serde_json::{Value, json};

use crate::field::Field;
use crate::grid::CellKind;

/// A number for JSON: ±∞ as the strings "inf"/"-inf" (JSON has no infinities).
pub fn json_f64(v: f64) -> Value {
    if v == f64::INFINITY {
        "inf".into()
    } else if v == f64::NEG_INFINITY {
        "-inf".into()
    } else {
        serde_json::Number::from_f64(v)
            .map(Value::Number)
            .unwrap_or_else(|| "nan".into())
    }
}

/// `v` as [`json_f64`] makes it, written: `"inf"`, `"-inf"` (and `"nan"`, which no field
/// holds) as strings, a finite number in serde_json's notation (it writes it).
pub fn write_json_value_f64<W: Write + ?Sized>(out: &mut W, v: f64) -> std::io::Result<()> {
    if v.is_finite() {
        serde_json::to_writer(out, &v).map_err(std::io::Error::from)
    } else if v == f64::INFINITY {
        out.write_all(b"\"inf\"")
    } else if v == f64::NEG_INFINITY {
        out.write_all(b"\"-inf\"")
    } else {
        out.write_all(b"\"nan\"")
    }
}

/// Writes a JSON object with the members `keys`, each value written by `value(key, out)`
/// (one JSON value each), compactly and in the order serde_json's `Map` keeps its keys: the
/// bytes `serde_json::to_writer` gives for the same object built as a `Value`, without
/// building it (big number arrays are streamed).
pub fn write_json_object<W: Write + ?Sized>(
    out: &mut W,
    keys: &[&str],
    mut value: impl FnMut(&str, &mut W) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let order: serde_json::Map<String, Value> = keys
        .iter()
        .map(|k| ((*k).to_owned(), Value::Null))
        .collect();
    out.write_all(b"{")?;
    for (n, key) in order.keys().enumerate() {
        if n > 0 {
            out.write_all(b",")?;
        }
        serde_json::to_writer(&mut *out, key).map_err(std::io::Error::from)?;
        out.write_all(b":")?;
        value(key, out)?;
    }
    out.write_all(b"}")
}

/// Writes the field as a JSON document: `scenario`, the geometry (`x0`, `y0`, `cell`, `nx`,
/// `ny`), `phase` and `solver` as given, the cell `kinds`, `v` and the stored `log_w`
/// (arrays row-major with index `j*nx + i`, `i` along x; ±∞ as the strings "inf"/"-inf").
/// The arrays are streamed: no `Value` per cell.
pub fn write_field_json<W: Write + ?Sized>(
    out: &mut W,
    field: &Field,
    scenario: &str,
    phase: &Value,
    solver: &Value,
) -> std::io::Result<()> {
    let g = field.grid();
    let [nx, ny] = g.shape();
    let o = g.origin();
    let small = json!({
        "scenario": scenario,
        "x0": o[0],
        "y0": o[1],
        "cell": g.cell(),
        "nx": nx,
        "ny": ny,
        "index": "j*nx + i, i along x",
        "phase": phase,
        "representation": "log_w: the solver stores log W per cell, W = 1 - V (V = 1 - exp(log_w)); -inf where W = 0",
        "solver": solver,
    });
    let small = small.as_object().expect("a json! object");
    let mut keys: Vec<&str> = small.keys().map(String::as_str).collect();
    keys.extend(["kinds", "v", "log_w"]);
    // The three kinds as serde writes them, once.
    let kind_text = |k: CellKind| serde_json::to_vec(&k).map_err(std::io::Error::from);
    let kinds = [
        kind_text(CellKind::Free)?,
        kind_text(CellKind::Goal)?,
        kind_text(CellKind::Unsafe)?,
    ];
    let numbers = |out: &mut W, values: &[f64]| -> std::io::Result<()> {
        out.write_all(b"[")?;
        for (n, &v) in values.iter().enumerate() {
            if n > 0 {
                out.write_all(b",")?;
            }
            write_json_value_f64(out, v)?;
        }
        out.write_all(b"]")
    };
    write_json_object(out, &keys, |key, out| match key {
        "kinds" => {
            out.write_all(b"[")?;
            for (n, k) in field.kinds().iter().enumerate() {
                if n > 0 {
                    out.write_all(b",")?;
                }
                out.write_all(match k {
                    CellKind::Free => &kinds[0],
                    CellKind::Goal => &kinds[1],
                    CellKind::Unsafe => &kinds[2],
                })?;
            }
            out.write_all(b"]")
        }
        "v" => numbers(out, field.values()),
        "log_w" => numbers(out, field.log_w()),
        other => serde_json::to_writer(&mut *out, &small[other]).map_err(std::io::Error::from),
    })
}

/// A NumPy `.npy` file (format 1.0) holding a C-order `float64` array of the given shape.
pub fn npy_f64(shape: &[usize], data: &[f64]) -> Vec<u8> {
    let mut out = npy_header("<f8", shape);
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// A NumPy `.npy` file holding a C-order `uint8` array (cell kinds: 0 free, 1 goal, 2 unsafe).
pub fn npy_kinds(shape: &[usize], kinds: &[CellKind]) -> Vec<u8> {
    let mut out = npy_header("|u1", shape);
    out.extend(kinds.iter().map(|k| match k {
        CellKind::Free => 0u8,
        CellKind::Goal => 1,
        CellKind::Unsafe => 2,
    }));
    out
}

fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape_txt = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // Magic (6) + version (2) + length (2) + dict + newline, padded to a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    dict.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_header_is_aligned_and_sized() {
        let b = npy_f64(&[2, 3], &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0]);
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + hlen) % 64, 0);
        assert_eq!(b.len(), 10 + hlen + 6 * 8);
        let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
        assert!(header.contains("'shape': (2, 3)") && header.ends_with('\n'));
        assert_eq!(&b[10 + hlen..10 + hlen + 8], &0.0f64.to_le_bytes());
    }

    /// The document as it was built before: a `Value` tree (the reference of the streamed
    /// writer).
    fn field_json(field: &Field, scenario: &str, phase: Value, solver: Value) -> Value {
        let g = field.grid();
        let [nx, ny] = g.shape();
        let o = g.origin();
        json!({
            "scenario": scenario,
            "x0": o[0],
            "y0": o[1],
            "cell": g.cell(),
            "nx": nx,
            "ny": ny,
            "index": "j*nx + i, i along x",
            "phase": phase,
            "representation": "log_w: the solver stores log W per cell, W = 1 - V (V = 1 - exp(log_w)); -inf where W = 0",
            "kinds": field.kinds(),
            "v": field.values().iter().map(|&v| json_f64(v)).collect::<Vec<_>>(),
            "log_w": field.log_w().iter().map(|&v| json_f64(v)).collect::<Vec<_>>(),
            "solver": solver,
        })
    }

    /// Byte for byte the document serde_json makes of the `Value` tree, on a field with
    /// every kind and awkward values (−0, subnormal, V rounding to 1, −∞).
    #[test]
    fn streamed_field_json_is_the_serde_document() {
        use crate::grid::{Grid, Mask};
        let grid = Grid::new([-0.5, 0.25], 0.1, [5, 3]).unwrap();
        let kinds: Vec<CellKind> = (0..15)
            .map(|k| match k % 5 {
                0 => CellKind::Goal,
                3 => CellKind::Unsafe,
                _ => CellKind::Free,
            })
            .collect();
        let mask = Mask::new(grid, kinds.clone()).unwrap();
        let free = [
            -0.0,
            -1e-310,
            -0.3,
            -745.0,
            -1e300,
            -123.456789,
            -2.5e-8,
            -1.0,
            -40.0,
        ];
        let mut next = free.iter().cycle();
        let log_w: Vec<f64> = kinds
            .iter()
            .map(|k| match k {
                CellKind::Goal => 0.0,
                CellKind::Unsafe => f64::NEG_INFINITY,
                CellKind::Free => *next.next().unwrap(),
            })
            .collect();
        let field = Field::from_log_w(&mask, log_w).unwrap();
        let phase = json!({"t": 0.5, "goal": 0, "active": ["G[0,5] !(x > 1)"], "goal_formula": "F[0,5](x < 0)"});
        let solver =
            json!({"solver": "multigrid-cg", "iterations": 7, "relative_residual": 3.2e-13});
        let mut ours = Vec::new();
        write_field_json(&mut ours, &field, "a \"name\"", &phase, &solver).unwrap();
        let theirs =
            serde_json::to_string(&field_json(&field, "a \"name\"", phase, solver)).unwrap();
        assert_eq!(String::from_utf8(ours).unwrap(), theirs);
    }

    #[test]
    fn infinities_become_strings() {
        assert_eq!(json_f64(f64::NEG_INFINITY), Value::from("-inf"));
        assert_eq!(json_f64(0.5), json!(0.5));
    }
}
