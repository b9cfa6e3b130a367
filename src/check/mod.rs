//! Checks of a compiled scenario: the field audit of every phase (and, with the closed loop,
//! the certification checks).

mod field_audit;

pub use field_audit::{FieldAudit, Finding, PhaseReport, Severity, audit_fields};
