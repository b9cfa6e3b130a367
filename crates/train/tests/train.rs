//! Training runs: determinism for a seed, and invalid settings refused.

use hclbf_train::{TrainConfig, train};

#[test]
fn short_training_is_deterministic_for_its_seed() {
    let cfg = TrainConfig {
        steps: 300,
        warmup: 100,
        batch: 32,
        hidden: 16,
        eval_every: 150,
        eval_episodes: 2,
        seed: 7,
        ..TrainConfig::default()
    };
    let mut calls = 0;
    let a = train(&cfg, &mut |_, _| calls += 1).unwrap();
    assert_eq!(calls, 300);
    assert_eq!(a.curve.len(), 2);
    let b = train(&cfg, &mut |_, _| {}).unwrap();
    assert_eq!(a.actor, b.actor, "same seed, same weights");
    let c = train(&TrainConfig { seed: 8, ..cfg }, &mut |_, _| {}).unwrap();
    assert_ne!(a.actor, c.actor);
    assert!(train(&TrainConfig { gamma: 1.0, ..cfg }, &mut |_, _| {}).is_err());
}
