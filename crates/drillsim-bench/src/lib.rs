//! Criterion benchmarks of drillsim live in `benches/`; this crate has no library code.
