//! Hostile command lines: every subcommand that reads a scenario, a sweep or a number, given
//! valid arguments and then one to three mutations — a value replaced by NaN, ±inf, 1e308,
//! 1e-300, 1e400, −1, 0, an empty or 5000-character string, a huge integer or invalid UTF-8;
//! a scenario or sweep file replaced by /dev/zero, a folder, a missing, empty, truncated,
//! binary or 2 MiB file; `--out` pointed at a file, a missing parent or an empty path; a
//! `--set` of any scenario field to a hostile value; unknown, repeated and unfinished flags —
//! and each result checked:
//! - no panic (exit 101 or "panicked" on stderr), no death by a signal, no hang (60 s per case);
//! - a failure exits non-zero with an `error:` message of 10–8000 bytes, and leaves no file
//!   (its `--out` absent, the case's folder holding only its inputs);
//! - a success leaves no temporary file and no NaN or inf in any CSV it wrote or in stdout.
//!
//! `cargo test --release --test hostile_cli` runs 150 cases with a fixed seed;
//! `scripts/hostile-campaign.sh --cli-cases N` runs N (docs/hostile-input.md has the result).
//! `observe` and `bench` are left out: they read no scenario and run fixed built-in work of
//! seconds to minutes.

use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// SplitMix64, as in the library's campaign: small, seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn pick<'a, T>(&mut self, v: &'a [T]) -> &'a T {
        &v[self.below(v.len())]
    }
}

/// Values that no field should take quietly.
const HOSTILE: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e400",
    "1e-300",
    "-1",
    "0",
    "",
    "18446744073709551616",
    "-9223372036854775809",
    "abc",
    "1:2:0",
    "1000:2000:1e-300",
    "5:1:1",
    "0:0",
    "1,2,,3",
    "[1e308]",
    "\"",
    "true",
    "0/0",
];

/// Every scenario field (the leaves of the shipped scenarios), for `--set`.
fn scenario_fields() -> Vec<String> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
    let mut out = std::collections::BTreeSet::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let v: toml::Value = toml::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
            leaves(&v, "", &mut out);
        }
    }
    out.insert("drive.kind".into());
    out.insert("operation.rotary_speed_rpm".into());
    out.insert("no.such.field".into());
    out.into_iter().collect()
}

fn leaves(v: &toml::Value, at: &str, out: &mut std::collections::BTreeSet<String>) {
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let p = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                leaves(x, &p, out);
            }
        }
        toml::Value::Array(a) if a.iter().any(|x| x.is_table()) => {
            for (i, x) in a.iter().enumerate() {
                leaves(x, &format!("{at}[{i}]"), out);
            }
        }
        _ => {
            out.insert(at.to_string());
        }
    }
}

/// Short runs: every simulating command gets these first, so a case takes milliseconds
/// unless a mutation asks for more (which the work estimate then refuses).
const SHORT: &[&str] = &[
    "--set",
    "simulation.duration_s=0.3",
    "--set",
    "simulation.metrics_window_s=0.1",
];

/// A valid command line of each kind, as (arguments, flags that take a value).
fn template(rng: &mut Rng, inputs: &Inputs) -> Vec<OsString> {
    let scenario = rng.pick(&["fig10", "fig11", "fig12", "stand", "table-c1", "j-well"]);
    let s = |v: &[&str]| v.iter().map(OsString::from).collect::<Vec<_>>();
    let mut a = match rng.below(13) {
        0 => s(&["run", scenario, "-q"]),
        1 => s(&["show", scenario]),
        2 => s(&["show", scenario, "--preset", "paper-text"]),
        3 => s(&["graph", scenario]),
        4 => s(&["modes", scenario, "--json", "--count", "3"]),
        5 => s(&[
            "stability",
            scenario,
            "--omega",
            "15",
            "--wob",
            "175e3",
            "--json",
        ]),
        6 => s(&["lqr", scenario, "--depths", "2200,4200", "--json"]),
        7 => s(&[
            "threshold",
            scenario,
            "--wob",
            "100e3,175e3",
            "--range",
            "1:80",
            "--tolerance",
            "0.5",
            "--drives",
            "conventional,strs",
        ]),
        8 => s(&["scan", "operation.wob_n", "100e3,150e3", scenario, "--json"]),
        9 => s(&["compare", "fig10", "fig12"]),
        11 => s(&[
            "torque-drag",
            scenario,
            "--step-m",
            "500",
            "--friction",
            "0.1,0.3",
        ]),
        10 => {
            let mut v = s(&["sweep"]);
            v.push(inputs.sweep.clone().into());
            v.extend(s(&["--jobs", "1", "-q"]));
            v
        }
        _ => s(&[
            "scan",
            "operation.rotary_speed_rad_s",
            "10:20:5",
            "--simulate",
        ]),
    };
    let cmd = a[0].to_str().unwrap().to_string();
    if matches!(cmd.as_str(), "run" | "compare" | "scan" | "threshold") {
        a.extend(s(SHORT));
    }
    if !matches!(cmd.as_str(), "show" | "validate" | "graph") {
        a.push("--out".into());
        a.push("out".into());
    }
    a
}

/// Files the mutations point at, in the case's folder.
struct Inputs {
    sweep: PathBuf,
    hostile_files: Vec<PathBuf>,
}

fn inputs(dir: &Path) -> Inputs {
    std::fs::create_dir_all(dir).unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    };
    let fig10 = include_str!("../../../scenarios/fig10.toml");
    let sweep = write(
        "small-sweep.toml",
        b"name = \"small\"\n[base]\nset = [\"simulation.duration_s=0.3\", \"simulation.metrics_window_s=0.1\"]\n[[axis]]\nfield = \"operation.wob_n\"\nvalues = [100e3, 150e3]\n",
    );
    let big = "# filler\n".repeat(2 * 1024 * 1024 / 9 + 1);
    let mut files = vec![
        write("empty.toml", b""),
        write("blank.toml", b"  \n\n"),
        write("binary.toml", &[0, 159, 146, 150, 0xff, 0xfe, 10]),
        write("nul.toml", b"name = \"a\0b\"\n"),
        write("truncated.toml", &fig10.as_bytes()[..fig10.len() / 2]),
        write("big.toml", big.as_bytes()),
        write("wrong-kind.toml", b"[[axis]]\nfield = 1\n"),
        write("deep.toml", "[a".repeat(10_000).as_bytes()),
        dir.join("missing.toml"),
        dir.to_path_buf(),
    ];
    #[cfg(target_os = "linux")]
    files.extend([PathBuf::from("/dev/zero"), PathBuf::from("/dev/null")]);
    Inputs {
        sweep,
        hostile_files: files,
    }
}

/// Applies one mutation to a command line.
fn mutate(a: &mut Vec<OsString>, rng: &mut Rng, inputs: &Inputs, fields: &[String]) {
    let flag_values: Vec<usize> = (1..a.len())
        .filter(|&i| {
            a[i - 1]
                .to_str()
                .is_some_and(|f| f.starts_with("--") && !matches!(f, "--json" | "--simulate"))
                && a[i].to_str().is_some_and(|v| !v.starts_with('-'))
        })
        .collect();
    // Weighted toward mutations that get past the argument parser into the checks.
    match rng.below(20) {
        // A flag's value (a number, a range, a list, a path) replaced by a hostile one.
        0..6 if !flag_values.is_empty() => {
            let i = *rng.pick(&flag_values);
            a[i] = (*rng.pick(HOSTILE)).into();
        }
        // Any scenario field set to a hostile value.
        0..12 => {
            a.push("--set".into());
            a.push(format!("{}={}", rng.pick(fields), rng.pick(HOSTILE)).into());
        }
        // The input file (a positional) replaced by a hostile file.
        12 | 13 => {
            let f = rng.pick(&inputs.hostile_files).clone().into_os_string();
            match a.get(1).and_then(|x| x.to_str()) {
                Some(x) if !x.starts_with('-') && a[0] != "scan" => a[1] = f,
                _ => a.insert(1, f),
            }
        }
        // --out at a file, below a missing folder, below a file, or empty.
        14 | 15 => {
            let out = match rng.below(5) {
                0 => inputs.sweep.clone(),
                1 => PathBuf::from("/proc/no/such/folder"),
                2 => inputs.sweep.join("below-a-file"),
                3 => PathBuf::from(""),
                _ => PathBuf::from("x".repeat(5000)),
            };
            match a.iter().position(|x| x == "--out") {
                Some(i) if i + 1 < a.len() => a[i + 1] = out.into_os_string(),
                _ => {
                    a.push("--out".into());
                    a.push(out.into_os_string());
                }
            }
        }
        // Unknown, repeated, unfinished flags; a huge or invalid-UTF-8 argument.
        16 => a.push((*rng.pick(&["--bogus", "--set", "--out", "-q", "--jobs"])).into()),
        17 => {
            let i = 1 + rng.below(a.len());
            a.insert(i, OsString::from_vec(vec![b'-', b'-', 0xff, 0xfe]));
        }
        _ => {
            let i = rng.below(a.len());
            a[i] = match rng.below(3) {
                0 => OsString::from_vec(vec![0xc3, 0x28, b'a']),
                1 => "y".repeat(100_000).into(),
                _ => "".into(),
            };
        }
    }
}

#[derive(Debug, Default)]
struct Tally {
    usage_errors: usize,
    errors: usize,
    ran: usize,
    slowest_s: f64,
    per_command: std::collections::BTreeMap<String, usize>,
}

/// Files in `dir` (recursively) not in `keep`.
fn new_files(dir: &Path, keep: &[PathBuf]) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if keep.contains(&p) {
                continue;
            }
            if p.is_dir() {
                stack.push(p.clone());
            }
            out.push(p);
        }
    }
    out
}

fn has_non_finite(text: &str) -> bool {
    text.split(|c: char| c == ',' || c.is_whitespace() || c == '|')
        .any(|w| matches!(w.trim_matches('"'), "NaN" | "nan" | "inf" | "-inf"))
}

/// Runs one case in `dir`; panics with the command line on a broken rule.
fn check(args: &[OsString], dir: &Path, keep: &[PathBuf], tally: &Mutex<Tally>) {
    let shown = format!(
        "{:?}",
        args.iter().map(|a| a.to_string_lossy()).collect::<Vec<_>>()
    );
    let shown = if shown.len() > 600 {
        format!("{}…", &shown[..600])
    } else {
        shown
    };
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_drillsim"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Drain the pipes on threads so that a chatty case cannot block on a full pipe.
    let mut out_pipe = child.stdout.take().unwrap();
    let mut err_pipe = child.stderr.take().unwrap();
    let out_t = std::thread::spawn(move || {
        let mut v = vec![];
        std::io::Read::read_to_end(&mut out_pipe, &mut v).ok();
        v
    });
    let err_t = std::thread::spawn(move || {
        let mut v = vec![];
        std::io::Read::read_to_end(&mut err_pipe, &mut v).ok();
        v
    });
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("{shown}: no result after 60 s (a hang)");
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let secs = started.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out_t.join().unwrap()).into_owned();
    let stderr = String::from_utf8_lossy(&err_t.join().unwrap()).into_owned();
    let code = status.code().unwrap_or_else(|| {
        panic!("{shown}: killed by a signal ({status:?}); stderr: {stderr:.500}")
    });
    assert!(
        code != 101 && !stderr.contains("panicked"),
        "{shown}: panicked: {stderr:.2000}"
    );
    let left = new_files(dir, keep);
    let temporaries: Vec<_> = left
        .iter()
        .filter(|p| p.to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(temporaries.is_empty(), "{shown}: left {temporaries:?}");
    let command = match args.first().and_then(|a| a.to_str()) {
        Some(c) if c.len() < 20 && !c.is_empty() => c.to_string(),
        _ => "(mangled)".to_string(),
    };
    if std::env::var_os("DRILLSIM_HOSTILE_TRACE").is_some() {
        let first = stderr.lines().next().unwrap_or("");
        eprintln!("exit {code} {secs:.2} s {shown:.300} | {first:.200}");
    }
    let mut t = tally.lock().unwrap_or_else(|e| e.into_inner());
    t.slowest_s = t.slowest_s.max(secs);
    *t.per_command.entry(command).or_default() += 1;
    if code == 0 {
        t.ran += 1;
        assert!(
            !has_non_finite(&stdout),
            "{shown}: non-finite number in stdout: {stdout:.1000}"
        );
        for p in &left {
            if p.extension().is_some_and(|e| e == "csv") {
                let text = std::fs::read_to_string(p).unwrap();
                assert!(
                    !has_non_finite(&text),
                    "{shown}: non-finite number in {}",
                    p.display()
                );
            }
        }
    } else {
        assert!(
            stderr.contains("error:") && stderr.len() >= 10 && stderr.len() <= 8000,
            "{shown}: exit {code} without a clear message ({} bytes): {stderr:.1000}",
            stderr.len()
        );
        assert!(left.is_empty(), "{shown}: exit {code} but left {left:?}");
        if code == 2 {
            t.usage_errors += 1;
        } else {
            t.errors += 1;
        }
    }
}

#[test]
fn hostile_command_lines_fail_clearly_or_run_clean() {
    let cases: usize = std::env::var("DRILLSIM_HOSTILE_CLI_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(150);
    let seed: u64 = std::env::var("DRILLSIM_HOSTILE_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20261215);
    let root = std::env::temp_dir().join(format!("drillsim-hostile-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let fields = scenario_fields();
    let tally = Mutex::new(Tally::default());
    let next = AtomicUsize::new(0);
    let started = Instant::now();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for worker in 0..threads {
            let (root, fields, tally, next) = (&root, &fields, &tally, &next);
            scope.spawn(move || {
                let dir = root.join(format!("worker-{worker}"));
                let inputs = inputs(&dir);
                let keep = new_files(&dir, &[]);
                loop {
                    let case = next.fetch_add(1, Ordering::Relaxed);
                    if case >= cases {
                        break;
                    }
                    let mut rng = Rng(seed ^ (case as u64).wrapping_mul(0x2545_f491_4f6c_dd1d));
                    let mut args = template(&mut rng, &inputs);
                    // One mutation in most cases, up to three; none in one case of twenty,
                    // which must run clean.
                    let count = [0, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 3, 3];
                    for _ in 0..*rng.pick(&count) {
                        mutate(&mut args, &mut rng, &inputs, fields);
                    }
                    check(&args, &dir, &keep, tally);
                    // Whatever a successful case wrote goes before the next one.
                    for p in new_files(&dir, &keep) {
                        if p.is_dir() {
                            let _ = std::fs::remove_dir_all(&p);
                        } else {
                            let _ = std::fs::remove_file(&p);
                        }
                    }
                }
            });
        }
    });
    let t = tally.into_inner().unwrap();
    println!(
        "{cases} command lines in {:.0} s: {} usage errors (exit 2), {} errors (exit 1), {} clean runs; slowest {:.1} s; per command {:?}",
        started.elapsed().as_secs_f64(),
        t.usage_errors,
        t.errors,
        t.ran,
        t.slowest_s,
        t.per_command
    );
    // The mutations must reach past the argument parser, and some cases must still run.
    assert!(t.errors > cases / 10, "{t:?}");
    assert!(t.ran > 0 || cases < 50, "{t:?}");
    let _ = std::fs::remove_dir_all(&root);
}
