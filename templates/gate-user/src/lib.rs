//! Your controller crate. Its safety gate is `tests/gate.rs`: every scenario in
//! `scenarios/` must come out `certified` by `hclbf`, with your learned actor
//! (`policies/my_actor.safetensors`) among the policies the filter is certified around.
