//! Writing a solved field: JSON (geometry, phase, kinds, V and the stored log W) and NumPy
//! `.npy` arrays.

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

/// The field as a JSON document. Arrays are row-major with index `j*nx + i` (`i` along x).
/// `phase` is merged in as given (time, goal, active constraints).
pub fn field_json(field: &Field, scenario: &str, phase: Value, solver: Value) -> Value {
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

    #[test]
    fn infinities_become_strings() {
        assert_eq!(json_f64(f64::NEG_INFINITY), Value::from("-inf"));
        assert_eq!(json_f64(0.5), json!(0.5));
    }
}
