//! Learned-policy inference: one `force` call of the shipped safetensors actor (plain f32
//! MLP, 4 → 64 → 64 → 2) and of the ONNX fixture actor through tract (4 → 8 → 8 → 2).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use hclbf::policy::OnnxPolicy;
use hclbf::policy::{ActorSpec, Policy};

fn bench_force(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut actor = hclbf::io::load_actor(&root.join("policies/cube_sac.safetensors")).unwrap();
    c.bench_function("learned/safetensors_force", |b| {
        b.iter(|| {
            actor.force(
                black_box(hclbf::point(0.1, -0.2)),
                hclbf::vector(0.05, 0.0),
                0.0,
                hclbf::point(0.25, 0.25),
            )
        })
    });
    let spec = ActorSpec {
        f_max: 1.0,
        pos_scale: 0.4,
        vel_scale: 0.5,
        alpha: 0.5,
    };
    let bytes = std::fs::read(root.join("tests/fixtures/onnx/actor.onnx")).unwrap();
    let mut onnx = OnnxPolicy::from_onnx(&bytes, spec, "actor.onnx").unwrap();
    c.bench_function("learned/onnx_force", |b| {
        b.iter(|| {
            onnx.force(
                black_box(hclbf::point(0.1, -0.2)),
                hclbf::vector(0.05, 0.0),
                0.0,
                hclbf::point(0.25, 0.25),
            )
        })
    });
}

criterion_group!(benches, bench_force);
criterion_main!(benches);
