//! Sweep files: expansion (counts, order, zip, ranges, seeds), validation before any run.

use drillsim::scenario::Scenario;
use drillsim::sweep::{in_shard, Sweep};

fn sweep(text: &str) -> Sweep {
    Sweep::from_toml(text, "test").expect("a valid sweep file")
}

fn floats(s: &Sweep, field: &str) -> Vec<f64> {
    s.expand()
        .unwrap()
        .iter()
        .map(|c| {
            c.values
                .iter()
                .find(|(f, _)| f == field)
                .and_then(|(_, v)| v.as_float())
                .unwrap()
        })
        .collect()
}

#[test]
fn a_grid_expands_row_major_with_the_first_axis_outermost() {
    let s = sweep(
        r#"
        [[axis]]
        field = "operation.wob_n"
        values = [100e3, 200e3]
        [[axis]]
        field = "operation.rotary_speed_rad_s"
        range = "10:30:10"
        "#,
    );
    let cases = s.expand().unwrap();
    assert_eq!(cases.len(), 6);
    assert_eq!(
        floats(&s, "operation.wob_n"),
        [1e5, 1e5, 1e5, 2e5, 2e5, 2e5]
    );
    assert_eq!(
        floats(&s, "operation.rotary_speed_rad_s"),
        [10.0, 20.0, 30.0, 10.0, 20.0, 30.0]
    );
    assert!(cases.iter().enumerate().all(|(k, c)| c.index == k));
    assert_eq!(
        cases[4].describe(),
        "operation.wob_n=200000.0, operation.rotary_speed_rad_s=20.0"
    );
}

#[test]
fn zipped_axes_advance_together_and_counted_axes_space_evenly() {
    let s = sweep(
        r#"
        [[axis]]
        field = "string.depth_m"
        values = [2000.0, 3000.0, 4000.0]
        zip = "d"
        [[axis]]
        field = "drive.stiffness_n_m_rad"
        count = 3
        from = 100.0
        to = 10000.0
        scale = "log"
        zip = "d"
        [[axis]]
        field = "operation.wob_n"
        count = 2
        from = 1e5
        to = 2e5
        "#,
    );
    assert_eq!(s.expand().unwrap().len(), 6);
    assert_eq!(
        floats(&s, "string.depth_m"),
        [2000.0, 2000.0, 3000.0, 3000.0, 4000.0, 4000.0]
    );
    let k = floats(&s, "drive.stiffness_n_m_rad");
    for (got, want) in k
        .iter()
        .zip([100.0, 100.0, 1000.0, 1000.0, 10000.0, 10000.0])
    {
        assert!((got - want).abs() < 1e-9 * want, "{got} {want}");
    }
    assert_eq!(
        floats(&s, "operation.wob_n"),
        [1e5, 2e5, 1e5, 2e5, 1e5, 2e5]
    );
    // Zipped axes of different lengths are an error naming the axis.
    let bad = sweep(
        r#"
        [[axis]]
        field = "string.depth_m"
        values = [2000.0, 3000.0]
        zip = "d"
        [[axis]]
        field = "operation.wob_n"
        values = [1e5]
        zip = "d"
        "#,
    );
    let e = bad.expand().unwrap_err().to_string();
    assert!(
        e.contains("axis[1] (operation.wob_n)") && e.contains("zip"),
        "{e}"
    );
}

#[test]
fn random_samples_reproduce_by_seed_and_cross_the_grid() {
    let text = r#"
        [[axis]]
        field = "operation.wob_n"
        values = [1e5, 2e5]
        [random]
        samples = 20
        seed = 11
        [[random.field]]
        field = "rock.friction_mu0"
        uniform = [0.04, 0.08]
        [[random.field]]
        field = "rock.friction_alpha"
        normal = [5.0, 0.5]
        "#;
    let a = sweep(text).expand().unwrap();
    let b = sweep(text).expand().unwrap();
    assert_eq!(a, b);
    assert_eq!(a.len(), 40);
    // The sample is innermost: the first 20 cases share the first WOB.
    assert!(a[..20]
        .iter()
        .all(|c| c.values[0].1.as_float() == Some(1e5)));
    // Latin hypercube: one μ₀ in each of the 20 strata of [0.04, 0.08).
    let mut strata: Vec<usize> = a[..20]
        .iter()
        .map(|c| ((c.values[1].1.as_float().unwrap() - 0.04) / 0.002) as usize)
        .collect();
    strata.sort();
    assert_eq!(strata, (0..20).collect::<Vec<_>>());
    // The second grid point gets the same samples.
    assert_eq!(a[0].values[1..], a[20].values[1..]);
    // Another seed, other samples.
    let c = sweep(&text.replace("seed = 11", "seed = 12"))
        .expand()
        .unwrap();
    assert_ne!(a, c);
}

#[test]
fn bad_axes_and_bad_case_values_are_rejected_before_anything_runs() {
    for (axis, needle) in [
        ("range = \"10:5:1\"", "stop is below start"),
        ("range = \"0:1:0\"", "step a finite number > 0"),
        ("range = \"0:1e9:1e-300\"", "more than"),
        ("count = 0\nfrom = 1.0\nto = 2.0", "count = 0"),
        (
            "count = 3\nfrom = -1.0\nto = 2.0\nscale = \"log\"",
            "from and to > 0",
        ),
        ("values = [1.0]\nrange = \"1:2:1\"", "exactly one"),
    ] {
        let s = sweep(&format!("[[axis]]\nfield = \"operation.wob_n\"\n{axis}\n"));
        let e = s.expand().unwrap_err().to_string();
        assert!(e.contains(needle), "{axis}: {e}");
    }
    // A negative WOB in the middle of an axis: the sweep names the case and the field.
    let s = sweep(
        r#"
        [[axis]]
        field = "operation.wob_n"
        values = [1e5, -5.0, 2e5]
        "#,
    );
    let cases = s.expand().unwrap();
    let e = s.validate(&Scenario::default(), &cases).unwrap_err();
    let text = drillsim::error_chain(&e);
    assert!(
        text.starts_with("case 1 (operation.wob_n=-5.0)") && text.contains("operation.wob_n = -5"),
        "{text}"
    );
    // An unknown field, likewise.
    let s = sweep("[[axis]]\nfield = \"operation.wobb\"\nvalues = [1.0]\n");
    let text = drillsim::error_chain(
        &s.validate(&Scenario::default(), &s.expand().unwrap())
            .unwrap_err(),
    );
    assert!(text.contains("unknown key 'wobb'"), "{text}");
}

#[test]
fn shards_partition_the_cases_evenly() {
    let n = 3;
    for total in [7usize, 9, 400] {
        let sizes: Vec<usize> = (1..=n)
            .map(|k| (0..total).filter(|&c| in_shard(c, k, n)).count())
            .collect();
        assert_eq!(sizes.iter().sum::<usize>(), total);
        assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1);
        assert!((0..total).all(|c| (1..=n).filter(|&k| in_shard(c, k, n)).count() == 1));
    }
}
