//! The slowest error poles of a scenario's observers (A − L C, 1/s), as docs/observer.md
//! quotes them: `cargo run --release --example observer_poles -- scenarios/fig10-observer.toml`.

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenarios/fig10-observer.toml".into());
    let s = drillsim::scenario::Scenario::from_file(std::path::Path::new(&path))
        .expect("a scenario file");
    let p = drillsim::model::Params::new(s).expect("a valid scenario");
    let o = drillsim::observer::Observer::new(&p).expect("observer design");
    for (name, poles) in [
        ("torsional", o.torsional_poles()),
        ("axial", o.axial_poles()),
    ] {
        let mut p: Vec<[f64; 2]> = poles.iter().copied().filter(|z| z[1] >= 0.0).collect();
        p.sort_by(|a, b| b[0].total_cmp(&a[0]));
        let slow: Vec<String> = p[..4]
            .iter()
            .map(|z| format!("{:.2} ± {:.2}i", z[0], z[1]))
            .collect();
        println!(
            "{name} ({} states): slowest {}",
            poles.len(),
            slow.join(", ")
        );
    }
}
