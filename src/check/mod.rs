//! Checks of a compiled scenario: the field audit of every phase, the lookahead of regions
//! that appear, the deadlines no run can meet (and, with the closed loop, the certification
//! checks); and the compiler's own soundness property ([`soundness`]),
//! shared by the property suite and `hclbf audit --self-check`.

mod deadline;
mod field_audit;
mod lookahead;
pub mod soundness;

pub use deadline::deadline_findings;
pub use field_audit::{FieldAudit, Finding, PhaseReport, Severity, audit_fields};
pub use lookahead::lookahead_findings;
pub use soundness::{SelfCheckReport, SelfCheckSettings, self_check};
