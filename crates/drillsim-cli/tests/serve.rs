//! `drillsim serve` from outside, over loopback: every hostile request gets a clear 4xx (or
//! a 503 "busy") and the next normal request is answered; 20 runs at once each repeat their
//! own scenario as run; a run whose stream closes is cancelled; the steering latency and the
//! delivery of rows at 1× real time are measured and printed (`--nocapture`; docs/serve.md).

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Server {
    child: Child,
    addr: String,
    _stdout: BufReader<std::process::ChildStdout>,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn server(args: &[&str]) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_drillsim"))
        .args(["serve", "--port", "0"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("drillsim serve starts");
    let mut line = String::new();
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    stdout.read_line(&mut line).unwrap();
    let addr = line
        .trim()
        .strip_prefix("drillsim serve: http://")
        .and_then(|a| a.strip_suffix('/'))
        .unwrap_or_else(|| panic!("address line: {line}"))
        .to_string();
    Server {
        child,
        addr,
        _stdout: stdout,
    }
}

/// One request: (status, body).
fn request(addr: &str, method: &str, path: &str, body: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let head = format!(
        "{method} {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    s.write_all(head.as_bytes()).unwrap();
    s.write_all(body.as_bytes()).unwrap();
    read_answer(&mut s)
}

fn read_answer(s: &mut TcpStream) -> (u16, String) {
    let mut text = String::new();
    let _ = s.read_to_string(&mut text);
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text
        .split_once("\r\n\r\n")
        .map_or("", |(_, b)| b)
        .to_string();
    (status, body)
}

fn json(body: &str) -> serde_json::Value {
    serde_json::from_str(body).unwrap_or_else(|e| panic!("{e}: {body}"))
}

fn healthy(addr: &str) {
    let (status, body) = request(addr, "GET", "/api/health", "");
    assert_eq!(status, 200, "{body}");
}

fn wait_done(addr: &str, id: u64) -> serde_json::Value {
    let start = Instant::now();
    loop {
        let (_, body) = request(addr, "GET", &format!("/api/runs/{id}"), "");
        let v = json(&body);
        if v["status"] != "running" && v["status"] != "paused" {
            return v;
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "run {id} never ended"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn hostile_requests_get_a_clear_4xx_and_change_nothing() {
    let srv = server(&[]);
    let addr = srv.addr.clone();
    // A slow client: half a request line, then nothing (answered 408 after 10 s).
    let slow = {
        let addr = addr.clone();
        std::thread::spawn(move || {
            let mut s = TcpStream::connect(&addr).unwrap();
            s.write_all(b"GET /api/health HT").unwrap();
            read_answer(&mut s)
        })
    };
    let cases: &[(&str, &str, String, u16, &str)] = &[
        ("GET", "/nowhere", String::new(), 404, "no such page"),
        ("DELETE", "/api/runs", String::new(), 405, "not allowed"),
        ("GET", "/../../etc/passwd", String::new(), 400, "refused"),
        ("GET", "/api/scenarios/..%2f..%2fetc%2fpasswd", String::new(), 400, "refused"),
        ("GET", "/api/runs/1/files/..%2Fsummary.json", String::new(), 400, "refused"),
        ("GET", "/api/scenarios/nosuch", String::new(), 404, "no built-in scenario"),
        ("POST", "/api/scenario", r#"{"text": "[operation\nwob_n = 5"}"#.into(), 422, "line 1"),
        (
            "POST",
            "/api/scenario",
            r#"{"builtin": "fig10", "sets": ["operation.wob_n=-5"]}"#.into(),
            422,
            "operation.wob_n = -5: must be a finite number > 0",
        ),
        ("POST", "/api/scenario", "{not json".into(), 400, "not JSON"),
        (
            "POST",
            "/api/runs",
            r#"{"builtin": "fig10", "sets": ["simulation.duration_s=1e9"]}"#.into(),
            422,
            "makes the run take at least 2.0e11 steps (simulation.duration_s / max_step_s), beyond the limit of 2e8",
        ),
        ("POST", "/api/runs", r#"{"builtin": "fig10", "speed": -1}"#.into(), 400, "speed"),
        ("POST", "/api/runs/999/steer", "{}".into(), 404, "no run"),
        ("GET", "/api/runs/1/files/summary.json", String::new(), 404, "no run"),
    ];
    for (method, path, body, want, text) in cases {
        let (status, answer) = request(&addr, method, path, body);
        assert_eq!(status, *want, "{method} {path}: {answer}");
        assert!(answer.contains(text), "{method} {path}: {answer}");
        healthy(&addr);
    }
    // An oversized upload: refused from its Content-Length, before the body is read.
    let mut s = TcpStream::connect(&addr).unwrap();
    s.write_all(b"POST /api/scenario HTTP/1.1\r\nContent-Length: 2000000\r\n\r\nname = \"x\"\n")
        .unwrap();
    let (status, answer) = read_answer(&mut s);
    assert_eq!(status, 413, "{answer}");
    assert!(
        answer.contains("over the limit of 1048576 bytes"),
        "{answer}"
    );
    healthy(&addr);
    // A head without end.
    let mut s = TcpStream::connect(&addr).unwrap();
    let _ = s.write_all(&vec![b'a'; 20_000]);
    assert_eq!(read_answer(&mut s).0, 431);
    healthy(&addr);
    // A flood: 150 idle connections at once fill the workers and the queue; those beyond
    // are answered 503 at once, and when the flood goes the server answers again.
    let mut flood = vec![];
    for _ in 0..150 {
        flood.push(TcpStream::connect(&addr).unwrap());
    }
    let mut busy = 0;
    for s in &mut flood {
        s.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let mut buf = [0u8; 64];
        if let Ok(n) = s.read(&mut buf) {
            if String::from_utf8_lossy(&buf[..n]).contains(" 503 ") {
                busy += 1;
            }
        }
    }
    drop(flood);
    println!("flood: 150 idle connections, {busy} answered 503 at once");
    assert!(busy > 0);
    std::thread::sleep(Duration::from_millis(300));
    healthy(&addr);
    let (status, answer) = slow.join().unwrap();
    assert_eq!(status, 408, "{answer}");
    healthy(&addr);
    // And a normal run still runs.
    let (status, body) = request(
        &addr,
        "POST",
        "/api/runs",
        r#"{"builtin": "fig10", "speed": 0, "sets": ["simulation.duration_s=4", "simulation.metrics_window_s=2"]}"#,
    );
    assert_eq!(status, 201, "{body}");
    let id = json(&body)["id"].as_u64().unwrap();
    assert_eq!(wait_done(&addr, id)["status"], "done");
    // The resolved scenario comes with each checked field's allowed range, the ones the
    // validation's messages state.
    let (status, body) = request(&addr, "POST", "/api/scenario", r#"{"builtin": "fig10"}"#);
    assert_eq!(status, 200, "{body}");
    let rules = &json(&body)["rules"];
    assert_eq!(rules["material.damping_ratio"], "[0, 10]", "{rules}");
    assert_eq!(rules["operation.wob_n"], "> 0", "{rules}");
    let (status, body) = request(
        &addr,
        "POST",
        "/api/scenario",
        r#"{"builtin": "fig10", "sets": ["material.damping_ratio=11"]}"#,
    );
    assert_eq!(status, 422, "{body}");
    assert!(body.contains("must lie in [0, 10]"), "{body}");
}

#[test]
fn the_number_of_runs_is_capped_and_a_closed_stream_cancels_its_run() {
    let srv = server(&["--max-runs", "2"]);
    let addr = &srv.addr;
    let slow = r#"{"builtin": "fig10", "speed": 1}"#;
    let a = json(&request(addr, "POST", "/api/runs", slow).1)["id"]
        .as_u64()
        .unwrap();
    let (status, _) = request(addr, "POST", "/api/runs", slow);
    assert_eq!(status, 201);
    let (status, body) = request(addr, "POST", "/api/runs", slow);
    assert_eq!(status, 503, "{body}");
    assert!(body.contains("busy: 2 simulations are running"), "{body}");
    // A bad steer is refused with the CLI's message and changes nothing.
    let (status, body) = request(
        addr,
        "POST",
        &format!("/api/runs/{a}/steer"),
        r#"{"rotary_speed_rad_s": 1e6}"#,
    );
    assert_eq!(status, 422, "{body}");
    assert!(body.contains("rotary_speed_rad_s = 1000000"), "{body}");
    let (status, body) = request(
        addr,
        "POST",
        &format!("/api/runs/{a}/steer"),
        r#"{"rpm": 3}"#,
    );
    assert_eq!(status, 400, "{body}");
    assert!(body.contains("unknown field `rpm`"), "{body}");
    let v = json(&request(addr, "GET", &format!("/api/runs/{a}"), "").1);
    assert_eq!(v["live_entries"], serde_json::json!([]), "{v}");
    // A page listens to run a, then closes: the run is cancelled.
    let mut s = TcpStream::connect(addr).unwrap();
    s.write_all(format!("GET /api/runs/{a}/stream HTTP/1.1\r\n\r\n").as_bytes())
        .unwrap();
    let mut buf = [0u8; 4096];
    let n = s.read(&mut buf).unwrap();
    assert!(String::from_utf8_lossy(&buf[..n]).contains("text/event-stream"));
    std::thread::sleep(Duration::from_millis(500));
    drop(s);
    let v = wait_done(addr, a);
    assert_eq!(v["status"], "cancelled", "{v}");
    assert!(v["time_s"].as_f64().unwrap() < 10.0, "{v}");
    // Its slot is free again.
    let (status, body) = request(addr, "POST", "/api/runs", slow);
    assert_eq!(status, 201, "{body}");
}

#[test]
fn twenty_runs_at_once_each_repeat_their_scenario_as_run() {
    let srv = server(&[]);
    let addr = srv.addr.clone();
    let out = std::env::temp_dir().join(format!("drillsim-serve-test-{}", std::process::id()));
    let started = Instant::now();
    let mut ids = vec![];
    for k in 0..20 {
        // Each its own: a rotary speed and a WOB of its own, paced at 5× real time.
        let body = format!(
            r#"{{"builtin": "fig10", "speed": 5, "sets": ["simulation.duration_s=20", "simulation.metrics_window_s=5", "operation.rotary_speed_rad_s={}", "operation.wob_n={}"]}}"#,
            10 + k,
            150e3 + 2e3 * k as f64
        );
        let (status, answer) = request(&addr, "POST", "/api/runs", &body);
        assert_eq!(status, 201, "{answer}");
        ids.push(json(&answer)["id"].as_u64().unwrap());
    }
    // Every other run steered once, while they all run.
    std::thread::sleep(Duration::from_secs(1));
    for (k, id) in ids.iter().enumerate().step_by(2) {
        let body = format!(r#"{{"rotary_speed_rad_s": {}}}"#, 30 + k);
        let (status, answer) = request(&addr, "POST", &format!("/api/runs/{id}/steer"), &body);
        assert_eq!(status, 200, "{answer}");
    }
    for id in &ids {
        let v = wait_done(&addr, *id);
        assert_eq!(v["status"], "done", "{v}");
    }
    println!(
        "20 runs of 20 s at 5× real time at once: all done {:.1} s after the first started",
        started.elapsed().as_secs_f64()
    );
    for (k, id) in ids.iter().enumerate() {
        let dir = out.join(id.to_string());
        std::fs::create_dir_all(&dir).unwrap();
        let (_, toml) = request(
            &addr,
            "GET",
            &format!("/api/runs/{id}/files/scenario.toml"),
            "",
        );
        let (_, csv) = request(
            &addr,
            "GET",
            &format!("/api/runs/{id}/files/timeseries.csv"),
            "",
        );
        assert_eq!(
            toml.matches("note = \"live\"").count(),
            usize::from(k % 2 == 0),
            "{toml}"
        );
        std::fs::write(dir.join("scenario.toml"), &toml).unwrap();
        let ok = Command::new(env!("CARGO_BIN_EXE_drillsim"))
            .args(["run", "scenario.toml", "--quiet", "--out", "again"])
            .current_dir(&dir)
            .status()
            .unwrap();
        assert!(ok.success());
        let again = std::fs::read_to_string(dir.join("again/timeseries.csv")).unwrap();
        assert!(
            csv == again,
            "run {id}: the live run's time series differs from its scenario as run's"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn steering_latency_and_row_delivery_at_real_time() {
    let srv = server(&[]);
    let addr = srv.addr.clone();
    // Fig. 10 with the observer on, at 1× real time.
    let (status, body) = request(
        &addr,
        "POST",
        "/api/runs",
        r#"{"builtin": "fig10-observer", "speed": 1}"#,
    );
    assert_eq!(status, 201, "{body}");
    let id = json(&body)["id"].as_u64().unwrap();
    let mut s = TcpStream::connect(&addr).unwrap();
    s.write_all(format!("GET /api/runs/{id}/stream HTTP/1.1\r\n\r\n").as_bytes())
        .unwrap();
    let reader = std::thread::spawn(move || {
        // For each rows message: its arrival (wall) and its last row's time (simulated).
        let mut r = BufReader::new(s);
        let start = Instant::now();
        let mut seen = vec![];
        let mut event = String::new();
        let mut line = String::new();
        while start.elapsed() < Duration::from_secs(8) {
            line.clear();
            if r.read_line(&mut line).unwrap_or(0) == 0 {
                break;
            }
            if let Some(e) = line.strip_prefix("event: ") {
                event = e.trim().to_string();
            } else if let Some(d) = line.strip_prefix("data: ") {
                if event == "rows" {
                    let v: serde_json::Value = serde_json::from_str(d).unwrap();
                    let last = v["rows"].as_array().unwrap().last().unwrap()[0]
                        .as_f64()
                        .unwrap();
                    seen.push((start.elapsed().as_secs_f64(), last));
                }
            }
        }
        seen
    });
    std::thread::sleep(Duration::from_secs(2));
    for k in 0..10 {
        let body = format!(r#"{{"rotary_speed_rad_s": {}}}"#, 15 + k);
        let (status, answer) = request(&addr, "POST", &format!("/api/runs/{id}/steer"), &body);
        assert_eq!(status, 200, "{answer}");
        std::thread::sleep(Duration::from_millis(300));
    }
    let seen = reader.join().unwrap();
    let v = json(&request(&addr, "GET", &format!("/api/runs/{id}"), "").1);
    let latency: Vec<f64> = v["steer_latency_ms"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l.as_f64().unwrap())
        .collect();
    request(&addr, "POST", &format!("/api/runs/{id}/cancel"), "{}");
    assert_eq!(latency.len(), 10, "{v}");
    let max = latency.iter().cloned().fold(0.0, f64::max);
    let mean = latency.iter().sum::<f64>() / latency.len() as f64;
    println!("steering latency (request to the simulation passing the change), 10 changes at 1× real time, Fig. 10 with the observer: mean {mean:.1} ms, max {max:.1} ms");
    // Rows at 1× real time: the wall time of arrival minus the simulated time, against its
    // smallest value: how late a row reaches the page beyond the pace.
    let offset = seen
        .iter()
        .map(|(w, t)| w - t)
        .fold(f64::INFINITY, f64::min);
    let late = seen.iter().map(|(w, t)| w - t - offset).fold(0.0, f64::max);
    let (w0, t0) = seen[0];
    let (w1, t1) = *seen.last().unwrap();
    println!(
        "rows at 1× real time: {} messages over {:.1} s, simulated/wall {:.3}, latest row {:.0} ms behind the earliest's pace",
        seen.len(),
        w1 - w0,
        (t1 - t0) / (w1 - w0),
        late * 1e3
    );
    assert!(seen.len() > 20);
}

#[test]
fn sweep_folders_show_their_maps_and_nothing_else() {
    let dir = std::env::temp_dir().join(format!("drillsim-serve-sweeps-{}", std::process::id()));
    let sweep = dir.join("map-a");
    std::fs::create_dir_all(&sweep).unwrap();
    std::fs::write(sweep.join("results.csv"), "case,ssi\n0,1\n1,2\n").unwrap();
    std::fs::write(sweep.join("ssi_map.png"), b"PNG fake").unwrap();
    std::fs::write(sweep.join("secret.txt"), "no").unwrap();
    std::fs::create_dir_all(dir.join("not-a-sweep")).unwrap();
    let srv = server(&["--sweeps", dir.to_str().unwrap()]);
    let addr = &srv.addr;
    let (status, body) = request(addr, "GET", "/api/sweeps", "");
    assert_eq!(status, 200);
    assert_eq!(
        json(&body),
        serde_json::json!([{ "name": "map-a", "cases": 2, "maps": ["ssi_map.png"] }])
    );
    let (status, body) = request(addr, "GET", "/api/sweeps/map-a/ssi_map.png", "");
    assert_eq!(status, 200);
    assert!(body.ends_with("PNG fake"), "{body}");
    for path in [
        "/api/sweeps/map-a/secret.txt",
        "/api/sweeps/map-a/results.csv",
        "/api/sweeps/not-a-sweep/x.png",
    ] {
        assert_eq!(request(addr, "GET", path, "").0, 404, "{path}");
    }
    assert_eq!(
        request(addr, "GET", "/api/sweeps/map-a/..%2Fmap-a%2Fsecret.txt", "").0,
        400
    );
    healthy(addr);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A stream's events until `done`: (name, data) each.
fn events_until_done(addr: &str, path: &str) -> Vec<(String, serde_json::Value)> {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    s.write_all(format!("GET {path} HTTP/1.1\r\n\r\n").as_bytes())
        .unwrap();
    let mut r = BufReader::new(s);
    let (mut out, mut event, mut line) = (vec![], String::new(), String::new());
    loop {
        line.clear();
        if r.read_line(&mut line).unwrap_or(0) == 0 {
            return out;
        }
        if let Some(e) = line.strip_prefix("event: ") {
            event = e.trim().to_string();
        } else if let Some(d) = line.strip_prefix("data: ") {
            out.push((event.clone(), json(d)));
            if event == "done" {
                return out;
            }
        }
    }
}

#[test]
fn a_replayed_record_streams_the_estimates_and_the_clis_summary() {
    let dir = std::env::temp_dir().join(format!("drillsim-serve-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let record = common::recorded_run(&dir);
    let text = std::fs::read_to_string(&record).unwrap();
    // The CLI's replay of the same record, window and scenario.
    let o = Command::new(env!("CARGO_BIN_EXE_drillsim"))
        .arg("replay")
        .arg(&record)
        .args([
            "--scenario",
            "fig10-observer",
            "--window",
            "6:12",
            "-q",
            "--out",
        ])
        .arg(dir.join("cli"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cli = json(&std::fs::read_to_string(dir.join("cli/summary.json")).unwrap());
    let cli_rows = std::fs::read_to_string(dir.join("cli/timeseries.csv")).unwrap();

    let srv = server(&[]);
    let addr = srv.addr.clone();
    let body = serde_json::json!({
        "builtin": "fig10-observer", "record": text, "record_name": "record.csv",
        "window": "6:12", "speed": 0,
    });
    let (status, answer) = request(&addr, "POST", "/api/replays", &body.to_string());
    assert_eq!(status, 201, "{answer}");
    let v = json(&answer);
    let id = v["id"].as_u64().unwrap();
    assert_eq!(v["samples"], 1201, "{v}");
    let events = events_until_done(&addr, &format!("/api/replays/{id}/stream"));
    let head = &events[0];
    assert_eq!(head.0, "columns");
    let columns: Vec<String> = serde_json::from_value(head.1["columns"].clone()).unwrap();
    assert!(
        columns.contains(&"bit_speed_rad_s".to_string()),
        "{columns:?}"
    );
    // Every update arrives, with the CLI's estimates (NaN, an estimate not yet made, as null).
    let rows: Vec<Vec<Option<f64>>> = events
        .iter()
        .filter(|(e, _)| e == "rows")
        .flat_map(|(_, d)| {
            serde_json::from_value::<Vec<Vec<Option<f64>>>>(d["rows"].clone()).unwrap()
        })
        .collect();
    assert_eq!(rows.len(), cli_rows.lines().count() - 1);
    let header: Vec<&str> = cli_rows.lines().next().unwrap().split(',').collect();
    for name in [
        "bit_speed_est_rad_s",
        "bit_speed_lagged_rad_s",
        "stuck_lagged",
    ] {
        let k = columns.iter().position(|c| c == name).unwrap();
        let j = header.iter().position(|c| *c == name).unwrap();
        for (row, line) in rows.iter().zip(cli_rows.lines().skip(1)) {
            // To an ulp: serde_json reads decimals to within one without its
            // float_roundtrip feature (the stream writes them shortest round-trip).
            let want: Option<f64> = line.split(',').nth(j).unwrap().parse().ok();
            let same = match (row[k], want) {
                (Some(a), Some(b)) => (a - b).abs() <= 1e-14 * b.abs().max(1.0),
                (a, b) => a == b,
            };
            assert!(same, "{name}: {:?} vs {want:?} in {line}", row[k]);
        }
    }
    // The summary: the library's, as the CLI's summary.json has it.
    let (name, done) = events.last().unwrap();
    assert_eq!(name, "done");
    assert_eq!(done["status"], "done", "{done}");
    let summary = &done["summary"];
    for key in [
        "samples",
        "restarts",
        "start_s",
        "end_s",
        "window",
        "sources",
        "estimates",
        "score",
    ] {
        assert_eq!(summary[key], cli[key], "{key}");
    }
    assert_eq!(done["mapping"], cli["mapping"]);
    assert!(summary["score"]["bit_speed_rms_rad_s"].as_f64().unwrap() >= 0.0);
    // Paced at 2× the record's time, then the page goes: cancelled, its slot free again.
    let paced = serde_json::json!({ "builtin": "fig10-observer", "record": text, "speed": 2 });
    let (status, answer) = request(&addr, "POST", "/api/replays", &paced.to_string());
    assert_eq!(status, 201, "{answer}");
    let id = json(&answer)["id"].as_u64().unwrap();
    let mut s = TcpStream::connect(&addr).unwrap();
    s.write_all(format!("GET /api/replays/{id}/stream HTTP/1.1\r\n\r\n").as_bytes())
        .unwrap();
    let mut buf = [0u8; 4096];
    let n = s.read(&mut buf).unwrap();
    assert!(String::from_utf8_lossy(&buf[..n]).contains("text/event-stream"));
    std::thread::sleep(Duration::from_millis(1000));
    drop(s);
    let start = Instant::now();
    let v = loop {
        let v = json(&request(&addr, "GET", &format!("/api/replays/{id}"), "").1);
        if v["status"] != "running" || start.elapsed() > Duration::from_secs(20) {
            break v;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(v["status"], "cancelled", "{v}");
    let t = v["time_s"].as_f64().unwrap();
    assert!(
        t > 0.5 && t < 6.0,
        "paced at 2×, cancelled after about 1 s: {v}"
    );
    assert_eq!(
        json(&request(&addr, "GET", "/api/health", "").1)["running"],
        0
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn hostile_replays_get_a_clear_4xx_and_the_server_stays_up() {
    let dir =
        std::env::temp_dir().join(format!("drillsim-serve-replay-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(common::recorded_run(&dir)).unwrap();
    let srv = server(&["--max-runs", "1"]);
    let addr = srv.addr.clone();
    let with = |extra: serde_json::Value| {
        let mut b = serde_json::json!({ "builtin": "fig10-observer", "record": text, "speed": 0 });
        for (k, v) in extra.as_object().unwrap() {
            b[k] = v.clone();
        }
        b.to_string()
    };
    let bad_line = text.replacen("\n0.05,", "\n0.05,fast", 1);
    let cases: Vec<(String, u16, &str)> = vec![
        (
            with(
                serde_json::json!({ "map": ["table_speed=TopRPM:rpm", "hook_load=hook_load_n:N", "current=current_a:A"] }),
            ),
            422,
            "no column `TopRPM` for table_speed",
        ),
        (
            with(serde_json::json!({ "map": ["speed=X:rpm"] })),
            422,
            "mapping `speed=X:rpm`: unknown channel `speed`",
        ),
        (
            with(serde_json::json!({ "map": ["surface_torque=STOR:rpm"] })),
            422,
            "an angular speed",
        ),
        (
            with(serde_json::json!({ "record": "\u{1}\u{2}garbage;;\"\n\u{0}\u{0}\n" })),
            422,
            "no mapping given and the header is not drillsim's own record's",
        ),
        (
            with(serde_json::json!({ "record": bad_line, "record_name": "../../rig.csv" })),
            422,
            "rig.csv:7, column `table_speed_rad_s`: `fast14",
        ),
        (with(serde_json::json!({ "record": "" })), 422, "empty"),
        (
            with(serde_json::json!({ "record": 5 })),
            400,
            "record: give the record's CSV text",
        ),
        (
            with(serde_json::json!({ "map": "table_speed=x" })),
            400,
            "map: must be a list",
        ),
        (
            with(serde_json::json!({ "window": "40" })),
            422,
            "window 40: expected START:END",
        ),
        (with(serde_json::json!({ "speed": -1 })), 400, "speed"),
        (
            with(serde_json::json!({ "builtin": "fig10" })),
            422,
            "the scenario has no observer",
        ),
        ("{not json".into(), 400, "not JSON"),
    ];
    for (body, want, text) in &cases {
        let (status, answer) = request(&addr, "POST", "/api/replays", body);
        assert_eq!(status, *want, "{answer}");
        assert!(answer.contains(text), "{answer}");
        healthy(&addr);
    }
    for (method, path, want) in [
        ("GET", "/api/replays/99", 404),
        ("GET", "/api/replays/99/stream", 404),
        ("POST", "/api/replays/99/cancel", 404),
        ("DELETE", "/api/replays", 405),
        ("GET", "/api/replays/..%2F1", 400),
    ] {
        assert_eq!(request(&addr, method, path, "").0, want, "{method} {path}");
    }
    // An oversized record: refused from its Content-Length, before the body is read.
    let mut s = TcpStream::connect(&addr).unwrap();
    s.write_all(b"POST /api/replays HTTP/1.1\r\nContent-Length: 9000000\r\n\r\n{\"record\": \"")
        .unwrap();
    let (status, answer) = read_answer(&mut s);
    assert_eq!(status, 413, "{answer}");
    assert!(
        answer.contains("over the limit of 8388608 bytes"),
        "{answer}"
    );
    healthy(&addr);
    // A replay counts against the running simulations' cap: with one running (paced at 1×,
    // 12 s), a run and a second replay are busy.
    let (status, answer) = request(
        &addr,
        "POST",
        "/api/replays",
        &with(serde_json::json!({ "speed": 1 })),
    );
    assert_eq!(status, 201, "{answer}");
    let id = json(&answer)["id"].as_u64().unwrap();
    let (status, answer) = request(&addr, "POST", "/api/replays", &with(serde_json::json!({})));
    assert_eq!(status, 503, "{answer}");
    assert!(
        answer.contains("busy: 1 simulations are running"),
        "{answer}"
    );
    let (status, _) = request(
        &addr,
        "POST",
        "/api/runs",
        r#"{"builtin": "fig10", "speed": 0}"#,
    );
    assert_eq!(status, 503);
    let (status, _) = request(&addr, "POST", &format!("/api/replays/{id}/cancel"), "{}");
    assert_eq!(status, 200);
    let events = events_until_done(&addr, &format!("/api/replays/{id}/stream"));
    assert_eq!(events.last().unwrap().1["status"], "cancelled");
    // Then a normal replay runs to its summary.
    let (status, answer) = request(&addr, "POST", "/api/replays", &with(serde_json::json!({})));
    assert_eq!(status, 201, "{answer}");
    let id = json(&answer)["id"].as_u64().unwrap();
    let events = events_until_done(&addr, &format!("/api/replays/{id}/stream"));
    assert_eq!(events.last().unwrap().1["status"], "done");
    // A window the record does not reach: the library's refusal, at the end.
    let (status, answer) = request(
        &addr,
        "POST",
        "/api/replays",
        &with(serde_json::json!({ "window": "5:60" })),
    );
    assert_eq!(status, 201, "{answer}");
    let id = json(&answer)["id"].as_u64().unwrap();
    let events = events_until_done(&addr, &format!("/api/replays/{id}/stream"));
    let last = &events.last().unwrap().1;
    assert!(
        last["status"]
            .as_str()
            .unwrap()
            .contains("before the window's end"),
        "{last}"
    );
    healthy(&addr);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Off loopback (`--listen 0.0.0.0`): a warning on standard error, the token printed with
/// the address, and every request refused (401) without it — with it, by query or bearer
/// header, answered.
#[test]
fn off_loopback_every_request_needs_the_printed_token() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_drillsim"))
        .args(["serve", "--port", "0", "--listen", "0.0.0.0"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("drillsim serve starts");
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut line = String::new();
    stdout.read_line(&mut line).unwrap();
    let rest = line
        .trim()
        .strip_prefix("drillsim serve: http://0.0.0.0:")
        .unwrap_or_else(|| panic!("address line: {line}"));
    let (port, token) = rest
        .split_once("/?token=")
        .unwrap_or_else(|| panic!("no token in: {line}"));
    assert!(token.len() >= 16, "token '{token}'");
    let mut err = String::new();
    BufReader::new(child.stderr.take().unwrap())
        .read_line(&mut err)
        .unwrap();
    let server = Server {
        child,
        addr: format!("127.0.0.1:{port}"),
        _stdout: stdout,
    };
    assert!(err.starts_with("warning: listening on 0.0.0.0"), "{err}");
    let (status, body) = request(&server.addr, "GET", "/api/health", "");
    assert_eq!(status, 401, "{body}");
    assert!(body.contains("needs its token"), "{body}");
    let wrong = format!("/api/health?token={}x", token);
    assert_eq!(request(&server.addr, "GET", &wrong, "").0, 401);
    let (status, _) = request(
        &server.addr,
        "GET",
        &format!("/api/health?token={token}"),
        "",
    );
    assert_eq!(status, 200);
    let mut s = TcpStream::connect(&server.addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    write!(
        s,
        "GET /api/drives HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {token}\r\nContent-Length: 0\r\n\r\n"
    )
    .unwrap();
    assert_eq!(read_answer(&mut s).0, 200);
}
