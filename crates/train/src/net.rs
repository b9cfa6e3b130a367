//! Trainable MLPs on candle: weights as `Var`s initialised from the trainer's seeded stream
//! (PyTorch's default, uniform in ±1/√fan_in), so a run is a function of its seed.

use candle_core::{DType, Device, Tensor, Var};

use super::TrainError;
use hclbf::policy::{Dense, Mlp, Rng};

/// One affine layer, `W` `[out, in]`.
pub(crate) struct Linear {
    w: Var,
    b: Var,
}

/// ReLU MLP with a linear output layer.
pub(crate) struct Net {
    layers: Vec<Linear>,
}

impl Net {
    /// Sizes `[in, hidden…, out]`.
    pub fn new(sizes: &[usize], rng: &mut Rng) -> Result<Net, TrainError> {
        let mut layers = Vec::new();
        for s in sizes.windows(2) {
            let (i, o) = (s[0], s[1]);
            let k = 1.0 / (i as f64).sqrt();
            let w: Vec<f32> = (0..i * o).map(|_| rng.uniform(-k, k) as f32).collect();
            let b: Vec<f32> = (0..o).map(|_| rng.uniform(-k, k) as f32).collect();
            layers.push(Linear {
                w: Var::from_tensor(&Tensor::from_vec(w, (o, i), &Device::Cpu)?)?,
                b: Var::from_tensor(&Tensor::from_vec(b, o, &Device::Cpu)?)?,
            });
        }
        Ok(Net { layers })
    }
    /// `x` `[batch, in]` → `[batch, out]`.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = x.clone();
        let last = self.layers.len() - 1;
        for (k, l) in self.layers.iter().enumerate() {
            h = h
                .matmul(&l.w.as_tensor().t()?)?
                .broadcast_add(l.b.as_tensor())?;
            if k < last {
                h = h.relu()?;
            }
        }
        Ok(h)
    }
    /// The trainable variables.
    pub fn vars(&self) -> Vec<Var> {
        self.layers
            .iter()
            .flat_map(|l| [l.w.clone(), l.b.clone()])
            .collect()
    }
    /// A copy with its own variables (for target networks).
    pub fn duplicate(&self) -> Result<Net, TrainError> {
        let copy =
            |v: &Var| -> candle_core::Result<Var> { Var::from_tensor(&v.as_tensor().copy()?) };
        Ok(Net {
            layers: self
                .layers
                .iter()
                .map(|l| {
                    Ok(Linear {
                        w: copy(&l.w)?,
                        b: copy(&l.b)?,
                    })
                })
                .collect::<candle_core::Result<_>>()?,
        })
    }
    /// Polyak averaging `self ← (1 − τ) self + τ src`.
    pub fn polyak(&self, src: &Net, tau: f64) -> candle_core::Result<()> {
        for (t, s) in self.vars().iter().zip(src.vars()) {
            t.set(&((t.as_tensor() * (1.0 - tau))? + (s.as_tensor() * tau)?)?)?;
        }
        Ok(())
    }
    /// The plain MLP of the first `rows` outputs of the last layer (all when `None`).
    pub fn to_mlp(&self, rows: Option<usize>) -> Result<Mlp, TrainError> {
        let last = self.layers.len() - 1;
        let mut dense = Vec::new();
        for (k, l) in self.layers.iter().enumerate() {
            let (o, i) = l.w.as_tensor().dims2()?;
            let keep = if k == last {
                rows.unwrap_or(o).min(o)
            } else {
                o
            };
            let w = l.w.as_tensor().narrow(0, 0, keep)?.to_dtype(DType::F32)?;
            let b = l.b.as_tensor().narrow(0, 0, keep)?;
            dense.push(Dense {
                inputs: i,
                outputs: keep,
                weight: w.flatten_all()?.to_vec1()?,
                bias: b.to_vec1()?,
            });
        }
        Ok(Mlp::new(dense, "trained actor")?)
    }
}
