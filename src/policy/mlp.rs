//! A plain multilayer perceptron (ReLU hidden layers, linear output) evaluated without the
//! tensor library, and its safetensors form. Used at run time, where one observation at a
//! time makes a tensor library's per-call overhead the dominant cost.

use std::collections::HashMap;

use safetensors::tensor::{Dtype, SafeTensors, TensorView};

use super::ActorError;

/// One affine layer: `y = W x + b`, `W` row-major `[out, in]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// Inputs.
    pub inputs: usize,
    /// Outputs.
    pub outputs: usize,
    /// `outputs × inputs`, row-major.
    pub weight: Vec<f32>,
    /// `outputs`.
    pub bias: Vec<f32>,
}

/// Layers applied in order, ReLU between them (not after the last).
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    layers: Vec<Dense>,
}

impl Mlp {
    /// Layers that chain (`layers[k].outputs == layers[k+1].inputs`, at least one layer,
    /// weight and bias lengths matching). `place` names the source in errors.
    pub fn new(layers: Vec<Dense>, place: &str) -> Result<Mlp, ActorError> {
        let bad = |name: String, expected: String, found: String| ActorError::BadTensor {
            place: place.to_owned(),
            name,
            expected,
            found,
        };
        if layers.is_empty() {
            return Err(ActorError::MissingTensor {
                place: place.to_owned(),
                name: "layers.0.weight".into(),
            });
        }
        for (k, l) in layers.iter().enumerate() {
            if l.inputs == 0 || l.outputs == 0 || l.weight.len() != l.inputs * l.outputs {
                return Err(bad(
                    format!("layers.{k}.weight"),
                    format!(
                        "{} values of a non-empty [out, in] matrix",
                        l.inputs * l.outputs
                    ),
                    format!(
                        "{} values for [{}, {}]",
                        l.weight.len(),
                        l.outputs,
                        l.inputs
                    ),
                ));
            }
            if l.bias.len() != l.outputs {
                return Err(bad(
                    format!("layers.{k}.bias"),
                    format!("[{}]", l.outputs),
                    format!("[{}]", l.bias.len()),
                ));
            }
            if k > 0 && layers[k - 1].outputs != l.inputs {
                return Err(bad(
                    format!("layers.{k}.weight"),
                    format!(
                        "{} inputs (the outputs of layer {})",
                        layers[k - 1].outputs,
                        k - 1
                    ),
                    format!("{} inputs", l.inputs),
                ));
            }
            if let Some(name) = [("weight", &l.weight), ("bias", &l.bias)]
                .iter()
                .find(|(_, v)| v.iter().any(|x| !x.is_finite()))
                .map(|(n, _)| format!("layers.{k}.{n}"))
            {
                return Err(ActorError::NonFinite {
                    place: place.to_owned(),
                    name,
                });
            }
        }
        Ok(Mlp { layers })
    }
    /// The layers.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }
    /// Input size.
    pub fn inputs(&self) -> usize {
        self.layers[0].inputs
    }
    /// Output size.
    pub fn outputs(&self) -> usize {
        self.layers[self.layers.len() - 1].outputs
    }
    /// The network's output for `x` (`x.len() == inputs()`, checked by the callers that
    /// take user input; a short slice reads as zero-padded, a long one is cut).
    pub fn forward(&self, x: &[f32]) -> Vec<f32> {
        let mut h: Vec<f32> = x.to_vec();
        h.resize(self.inputs(), 0.0);
        let last = self.layers.len() - 1;
        for (k, l) in self.layers.iter().enumerate() {
            let mut y = l.bias.clone();
            for (o, yo) in y.iter_mut().enumerate() {
                let row = &l.weight[o * l.inputs..(o + 1) * l.inputs];
                *yo += row.iter().zip(&h).map(|(w, x)| w * x).sum::<f32>();
                if k < last {
                    *yo = yo.max(0.0);
                }
            }
            h = y;
        }
        h
    }
    /// The safetensors bytes: `layers.K.weight` `[out, in]` and `layers.K.bias` `[out]`, F32
    /// little-endian, with `metadata`. Written here rather than by the safetensors crate
    /// so that the header's keys are sorted and the same actor always gives the same
    /// bytes (the crate's writer follows a `HashMap`'s per-process order).
    pub fn to_safetensors(&self, metadata: HashMap<String, String>) -> Result<Vec<u8>, ActorError> {
        let mut tensors: Vec<(String, Vec<usize>, &[f32])> = Vec::new();
        for (k, l) in self.layers.iter().enumerate() {
            tensors.push((
                format!("layers.{k}.weight"),
                vec![l.outputs, l.inputs],
                &l.weight,
            ));
            tensors.push((format!("layers.{k}.bias"), vec![l.outputs], &l.bias));
        }
        tensors.sort_by(|a, b| a.0.cmp(&b.0));
        let mut header = serde_json::Map::new();
        // Sorted whether or not serde_json keeps insertion order.
        let sorted: std::collections::BTreeMap<String, String> = metadata.into_iter().collect();
        let meta: serde_json::Map<String, serde_json::Value> = sorted
            .into_iter()
            .map(|(k, v)| (k, serde_json::Value::String(v)))
            .collect();
        header.insert("__metadata__".into(), serde_json::Value::Object(meta));
        let mut data = Vec::new();
        for (name, shape, values) in &tensors {
            let start = data.len();
            data.extend(le_bytes(values));
            header.insert(
                name.clone(),
                serde_json::json!({"dtype": "F32", "shape": shape, "data_offsets": [start, data.len()]}),
            );
        }
        let mut text = serde_json::to_string(&serde_json::Value::Object(header))
            .map_err(|e| ActorError::Encode(e.to_string()))?
            .into_bytes();
        // The format allows trailing spaces in the header; 8-byte alignment of the data
        // lets readers map the tensors in place.
        while text.len() % 8 != 0 {
            text.push(b' ');
        }
        let mut out = Vec::with_capacity(8 + text.len() + data.len());
        out.extend((text.len() as u64).to_le_bytes());
        out.extend(text);
        out.extend(data);
        Ok(out)
    }
    /// Reads an MLP and the metadata from safetensors bytes; `place` names the source.
    pub fn from_safetensors(
        bytes: &[u8],
        place: &str,
    ) -> Result<(Mlp, HashMap<String, String>), ActorError> {
        let st_err = |e: safetensors::SafeTensorError| ActorError::Safetensors {
            place: place.to_owned(),
            message: e.to_string(),
        };
        let (_, meta) = SafeTensors::read_metadata(bytes).map_err(st_err)?;
        let st = SafeTensors::deserialize(bytes).map_err(st_err)?;
        let mut layers = Vec::new();
        for k in 0.. {
            let (wn, bn) = (format!("layers.{k}.weight"), format!("layers.{k}.bias"));
            let w = match st.tensor(&wn) {
                Ok(w) => w,
                Err(_) if k > 0 => break,
                Err(_) => {
                    return Err(ActorError::MissingTensor {
                        place: place.to_owned(),
                        name: wn,
                    });
                }
            };
            let b = st.tensor(&bn).map_err(|_| ActorError::MissingTensor {
                place: place.to_owned(),
                name: bn.clone(),
            })?;
            let shape_err = |name: &str, expected: &str, v: &TensorView| ActorError::BadTensor {
                place: place.to_owned(),
                name: name.to_owned(),
                expected: expected.to_owned(),
                found: format!("{:?} {:?}", v.dtype(), v.shape()),
            };
            if w.dtype() != Dtype::F32 || w.shape().len() != 2 {
                return Err(shape_err(&wn, "F32 [out, in]", &w));
            }
            if b.dtype() != Dtype::F32 || b.shape() != [w.shape()[0]] {
                return Err(shape_err(&bn, &format!("F32 [{}]", w.shape()[0]), &b));
            }
            layers.push(Dense {
                inputs: w.shape()[1],
                outputs: w.shape()[0],
                weight: from_le_bytes(w.data()),
                bias: from_le_bytes(b.data()),
            });
        }
        let mlp = Mlp::new(layers, place)?;
        Ok((mlp, meta.metadata().clone().unwrap_or_default()))
    }
}

fn le_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn from_le_bytes(b: &[u8]) -> Vec<f32> {
    b.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> Mlp {
        Mlp::new(
            vec![
                Dense {
                    inputs: 2,
                    outputs: 2,
                    weight: vec![1.0, -1.0, 0.5, 0.5],
                    bias: vec![0.0, -1.0],
                },
                Dense {
                    inputs: 2,
                    outputs: 1,
                    weight: vec![2.0, 3.0],
                    bias: vec![0.25],
                },
            ],
            "t",
        )
        .unwrap()
    }

    #[test]
    fn forward_by_hand() {
        // x = (3, 1): h = relu(3 − 1, 0.5·4 − 1) = (2, 1); y = 2·2 + 3·1 + 0.25.
        assert_eq!(small().forward(&[3.0, 1.0]), vec![7.25]);
        // x = (−1, 1): h = relu(−2, −1) = (0, 0); y = 0.25.
        assert_eq!(small().forward(&[-1.0, 1.0]), vec![0.25]);
    }

    #[test]
    fn safetensors_round_trip_and_errors() {
        let m = small();
        let meta = HashMap::from([("k".to_string(), "v".to_string())]);
        let bytes = m.to_safetensors(meta.clone()).unwrap();
        // Two maps with their own hash seeds and insertion orders give the same bytes.
        let keys = ["a", "b", "c", "d", "e", "f"];
        let m1: HashMap<String, String> =
            keys.iter().map(|k| (k.to_string(), k.repeat(2))).collect();
        let m2: HashMap<String, String> = keys
            .iter()
            .rev()
            .map(|k| (k.to_string(), k.repeat(2)))
            .collect();
        assert_eq!(m.to_safetensors(m1).unwrap(), m.to_safetensors(m2).unwrap());
        let (back, meta2) = Mlp::from_safetensors(&bytes, "t").unwrap();
        assert_eq!(back, m);
        assert_eq!(meta2, meta);
        assert!(matches!(
            Mlp::from_safetensors(b"garbage", "g"),
            Err(ActorError::Safetensors { .. })
        ));
        let mut bad = m.layers().to_vec();
        bad[1].inputs = 3;
        bad[1].weight = vec![0.0; 3];
        assert!(matches!(
            Mlp::new(bad, "b"),
            Err(ActorError::BadTensor { .. })
        ));
        let mut nan = m.layers().to_vec();
        nan[0].bias[1] = f32::NAN;
        assert!(matches!(
            Mlp::new(nan, "n"),
            Err(ActorError::NonFinite { .. })
        ));
    }
}
