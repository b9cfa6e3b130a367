//! Learning suite: the run-time MLP against a naive f64 evaluation, the actor file round
//! trip, the policy's force bound, and the cube's integrator against its closed form.

use hclbf::policy::cube::{CubeConfig, CubeEnv};
use hclbf::policy::{ActorSpec, LearnedPolicy, Policy};
use hclbf::policy::{Dense, Mlp};
use proptest::prelude::*;

use crate::common;

fn cfg(cases: u32) -> ProptestConfig {
    common::config("counterexamples/proptest/learn.txt", cases)
}

/// Random MLPs of 1–3 layers with widths 1–6 and weights in [−2, 2].
fn mlp() -> impl Strategy<Value = Mlp> {
    (1usize..=6, prop::collection::vec(1usize..=6, 1..=3))
        .prop_flat_map(|(input, widths)| {
            let mut sizes = vec![input];
            sizes.extend(widths);
            let layers: Vec<_> = sizes
                .windows(2)
                .map(|s| {
                    let (i, o) = (s[0], s[1]);
                    (
                        prop::collection::vec(-2.0f32..2.0, i * o),
                        prop::collection::vec(-2.0f32..2.0, o),
                    )
                        .prop_map(move |(weight, bias)| Dense {
                            inputs: i,
                            outputs: o,
                            weight,
                            bias,
                        })
                })
                .collect();
            layers
        })
        .prop_map(|layers| Mlp::new(layers, "strategy").unwrap())
}

/// The textbook evaluation in f64: `h ← max(0, W h + b)` per hidden layer.
fn naive(m: &Mlp, x: &[f64]) -> Vec<f64> {
    let mut h = x.to_vec();
    let n = m.layers().len();
    for (k, l) in m.layers().iter().enumerate() {
        h = (0..l.outputs)
            .map(|o| {
                let s: f64 = (0..l.inputs)
                    .map(|i| f64::from(l.weight[o * l.inputs + i]) * h[i])
                    .sum::<f64>()
                    + f64::from(l.bias[o]);
                if k + 1 < n { s.max(0.0) } else { s }
            })
            .collect();
    }
    h
}

proptest! {
    #![proptest_config(cfg(128))]

    #[test]
    fn forward_matches_naive_f64((m, x) in mlp().prop_flat_map(|m| {
        let n = m.inputs();
        (Just(m), prop::collection::vec(-3.0f32..3.0, n))
    })) {
        let got = m.forward(&x);
        let want = naive(&m, &x.iter().map(|v| f64::from(*v)).collect::<Vec<_>>());
        // f32 accumulation over ≤ 6 terms of size ≤ 2·(6·2·3 + 2) per layer, 3 layers:
        // values stay below ~1e4, and f32's 6e-8 relative error per operation stays below
        // 1e-3 absolute with a wide margin.
        for (g, w) in got.iter().zip(&want) {
            prop_assert!((f64::from(*g) - w).abs() <= 1e-3 + 1e-5 * w.abs(), "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn safetensors_round_trip(m in mlp()) {
        let bytes = m.to_safetensors(Default::default()).unwrap();
        let (back, _) = Mlp::from_safetensors(&bytes, "p").unwrap();
        prop_assert_eq!(back, m);
    }

    #[test]
    fn force_is_bounded_and_finite(
        p in prop::array::uniform2(-5.0f64..5.0),
        v in prop::array::uniform2(-5.0f64..5.0),
        g in prop::array::uniform2(-5.0f64..5.0),
    ) {
        let mut pol = shipped();
        let f = pol.force(p.into(), v.into(), 0.0, g.into());
        let fm = pol.spec().f_max;
        prop_assert!(f.iter().all(|x| x.is_finite() && x.abs() <= fm), "{f:?}");
    }

    #[test]
    fn constant_force_matches_the_closed_form(a in prop::array::uniform2(-1.0f32..1.0), n in 1usize..200) {
        // Semi-implicit Euler on m v' = F − v/α from rest: v_k = αF (1 − r^k) with
        // r = 1 − Δt/(mα); x_k = Δt Σ_{j=1..k} v_j (positions use the updated velocity).
        let c = CubeConfig { bound: 1e9, max_steps: usize::MAX, ..CubeConfig::default() };
        let mut env = CubeEnv::new(c);
        env.reset_to([0.0, 0.0], [1e6, 1e6]);
        for _ in 0..n {
            env.step(a);
        }
        let r = 1.0 - c.dt / (c.mass * c.alpha);
        for (i, &ai) in a.iter().enumerate() {
            let vinf = c.alpha * c.f_max * f64::from(ai);
            let v = vinf * (1.0 - r.powi(n as i32));
            // Σ_{j=1..n} (1 − r^j) = n − r (1 − r^n)/(1 − r).
            let x = c.dt * vinf * (n as f64 - r * (1.0 - r.powi(n as i32)) / (1.0 - r));
            // Rounding of n ≤ 200 steps of size ≤ 0.5: 1e-12 absolute.
            prop_assert!((env.velocity()[i] - v).abs() < 1e-12, "v {} vs {v}", env.velocity()[i]);
            prop_assert!((env.position()[i] - x).abs() < 1e-12, "x {} vs {x}", env.position()[i]);
        }
    }
}

fn shipped() -> LearnedPolicy {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("policies/cube_sac.safetensors");
    hclbf::io::load_actor(&path).unwrap()
}

#[test]
fn spec_of_the_shipped_actor() {
    let p = shipped();
    let want = ActorSpec {
        f_max: 1.0,
        pos_scale: 0.4,
        vel_scale: 0.5,
        alpha: 0.5,
    };
    assert_eq!(p.spec(), &want);
}
