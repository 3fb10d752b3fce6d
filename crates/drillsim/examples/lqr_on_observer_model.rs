//! The paper's LQR closed around the observer's own chain model (without the angle term,
//! which integrates the table speed): its rightmost eigenvalues, for three segmentings.
//! `cargo run --release --example lqr_on_observer_model` (docs/observer.md).

use faer::Mat;

fn main() {
    for segs in [(2u32, 2u32), (5, 5), (10, 10)] {
        let mut s = drillsim::scenario::Scenario::default();
        s.observer.pipe_segments = segs.0;
        s.observer.collar_segments = segs.1;
        let p = drillsim::model::Params::new(s).expect("a valid scenario");
        let m = drillsim::observer::chain::torsional(&p, false);
        let k = drillsim::controllers::lqr::design(&p, &Default::default())
            .expect("LQR design")
            .gains;
        let n = m.a.nrows();
        // V = −K [I, ω_rt, Σθ, ω_b] on the chain's states.
        let mut kc = vec![0.0; n];
        kc[0] += k[0];
        kc[1] += k[2];
        for i in m.twists.clone() {
            kc[i] += k[3];
        }
        kc[m.bit_speed] += k[4];
        let closed = Mat::<f64>::from_fn(n, n, |i, j| m.a[(i, j)] - m.b[(i, 0)] * kc[j]);
        let mut ev: Vec<(f64, f64)> = closed
            .eigenvalues()
            .expect("eigenvalues")
            .iter()
            .map(|z| (z.re, z.im))
            .filter(|z| z.1 >= 0.0 && z.0.abs() + z.1.abs() > 1e-9)
            .collect();
        ev.sort_by(|a, b| b.0.total_cmp(&a.0));
        let show: Vec<String> = ev[..3]
            .iter()
            .map(|(re, im)| format!("{re:.3} ± {im:.3}i"))
            .collect();
        println!("1/{}/{}: rightmost {}", segs.0, segs.1, show.join(", "));
    }
}
