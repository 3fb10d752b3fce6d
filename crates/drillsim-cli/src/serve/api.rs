//! The routes: the page's files and the JSON API under /api/ (docs/serve.md). Each
//! handler is a few library calls; the model, the runs and the files are the library's
//! and the CLI's own.

use super::http::{Request, Response};
use super::replays::{Job, ReplayRun, Replays};
use super::runs::{status_name, Registry, Run, Status, SteerRequest};
use drillsim::scenario::Scenario;
use serde_json::{json, Value};
use std::sync::Arc;

const INDEX: &str = include_str!("page/index.html");
const APP_JS: &str = include_str!("page/app.js");
const APP_CSS: &str = include_str!("page/app.css");

/// The columns a page is sent (the downloads have them all).
pub const STREAMED: &[&str] = &[
    "time_s",
    "table_speed_rad_s",
    "bit_speed_rad_s",
    "rotary_speed_set_rad_s",
    "surface_torque_n_m",
    "wob_n",
    "tob_n_m",
    "hook_load_n",
    "stuck",
];
/// And with the observer on, its estimates.
pub const STREAMED_OBSERVER: &[&str] = &[
    "bit_speed_est_rad_s",
    "bit_speed_lagged_rad_s",
    "tob_est_n_m",
    "wob_est_n",
    "stuck_est",
];

/// The files of a finished run, by name.
const FILES: &[&str] = &[
    "timeseries.csv",
    "events.csv",
    "summary.json",
    "overview.png",
    "overview.svg",
    "record.csv",
    "scenario.toml",
];

/// Answers one request (not a stream); `sweeps` is `--sweeps DIR`.
pub fn handle(
    req: &Request,
    runs: &Registry,
    replays: &Replays,
    sweeps: Option<&std::path::Path>,
) -> Response {
    let segments: Vec<&str> = req.path.trim_start_matches('/').split('/').collect();
    match (req.method.as_str(), segments.as_slice()) {
        ("GET", [""] | ["index.html"]) => Response::bytes("text/html; charset=utf-8", INDEX.into()),
        ("GET", ["app.js"]) => Response::bytes("text/javascript; charset=utf-8", APP_JS.into()),
        ("GET", ["app.css"]) => Response::bytes("text/css; charset=utf-8", APP_CSS.into()),
        ("GET", ["api", "health"]) => Response::json(
            200,
            &json!({ "ok": true, "running": runs.running(), "max_running": runs.max_running }),
        ),
        ("GET", ["api", "scenarios"]) => Response::json(
            200,
            &json!(crate::scenarios::BUILT_IN
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()),
        ),
        ("GET", ["api", "sweeps"]) => Response::json(
            200,
            &json!(sweeps
                .map_or(vec![], super::sweeps::list)
                .iter()
                .map(|s| json!({
                    "name": s.name, "cases": s.cases, "maps": s.maps,
                }))
                .collect::<Vec<_>>()),
        ),
        ("GET", ["api", "sweeps", sweep, file]) => match sweeps {
            None => Response::error(404, "no sweep folders: start the server with --sweeps DIR"),
            Some(dir) => match super::sweeps::picture(dir, sweep, file) {
                Ok(png) => Response::bytes("image/png", png),
                Err(message) => Response::error(404, message),
            },
        },
        ("GET", ["api", "drives"]) => Response::json(
            200,
            &json!({ "kinds": drillsim::scenario::DriveSpec::KINDS }),
        ),
        ("GET", ["api", "scenarios", name]) => {
            let name = name.strip_suffix(".toml").unwrap_or(name);
            match crate::scenarios::named(name) {
                Some(text) => Response::json(200, &json!({ "name": name, "text": text })),
                None => Response::error(404, format!("no built-in scenario '{name}'")),
            }
        }
        ("POST", ["api", "scenario"]) => match scenario_of(req) {
            Ok((s, _, _)) => match resolved(&s) {
                Ok(v) => Response::json(200, &v),
                Err(r) => r,
            },
            Err(r) => r,
        },
        ("POST", ["api", "runs"]) => create_run(req, runs),
        ("GET", ["api", "runs", id]) => {
            with_run(runs, id, |run| Response::json(200, &describe(run)))
        }
        ("POST", ["api", "runs", id, "steer"]) => with_run(runs, id, |run| steer(req, run)),
        ("POST", ["api", "runs", id, "cancel"]) => with_run(runs, id, |run| {
            run.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
            run.changed.notify_all();
            Response::json(200, &json!({ "cancelled": true }))
        }),
        ("GET", ["api", "runs", id, "files", name]) => with_run(runs, id, |run| file(run, name)),
        ("POST", ["api", "replays"]) => create_replay(req, runs, replays),
        ("GET", ["api", "replays", id]) => {
            with_replay(replays, id, |r| Response::json(200, &r.describe()))
        }
        ("POST", ["api", "replays", id, "cancel"]) => with_replay(replays, id, |r| {
            r.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
            Response::json(200, &json!({ "cancelled": true }))
        }),
        (_, [""] | ["index.html"] | ["app.js"] | ["app.css"] | ["api", "health" | "drives"])
        | (_, ["api", "scenarios" | "sweeps", ..])
        | (_, ["api", "scenario"])
        | (_, ["api", "runs" | "replays", ..]) => Response::error(
            405,
            format!("{} is not allowed on {}", req.method, req.path),
        ),
        _ => Response::error(404, format!("no such page or API: {}", req.path)),
    }
}

/// The run of an id in the path.
fn with_run(runs: &Registry, id: &str, f: impl FnOnce(&Arc<Run>) -> Response) -> Response {
    match id.parse::<u64>().ok().and_then(|i| runs.get(i)) {
        Some(run) => f(&run),
        None => Response::error(404, format!("no run '{id}'")),
    }
}

/// The replay of an id in the path.
fn with_replay(
    replays: &Replays,
    id: &str,
    f: impl FnOnce(&Arc<ReplayRun>) -> Response,
) -> Response {
    match id.parse::<u64>().ok().and_then(|i| replays.get(i)) {
        Some(r) => f(&r),
        None => Response::error(404, format!("no replay '{id}'")),
    }
}

/// A request's scenario: a JSON body {"text" or "builtin", "sets", ...} or a bare TOML
/// text; changed and validated as the CLI does. Also answers the JSON body.
pub fn scenario_of(req: &Request) -> Result<(Scenario, Value, String), Response> {
    let body = std::str::from_utf8(&req.body)
        .map_err(|_| Response::error(400, "the body is not UTF-8 text"))?;
    let is_json = req
        .header("content-type")
        .is_some_and(|c| c.starts_with("application/json"));
    let doc: Value = if is_json {
        serde_json::from_str(body)
            .map_err(|e| Response::error(400, format!("the body is not JSON: {e}")))?
    } else {
        json!({ "text": body })
    };
    let sets: Vec<String> = match doc.get("sets") {
        None | Some(Value::Null) => vec![],
        Some(v) => serde_json::from_value(v.clone())
            .map_err(|_| Response::error(400, "sets: must be a list of \"path=value\" texts"))?,
    };
    let (text, origin) = match (doc.get("text"), doc.get("builtin")) {
        (Some(Value::String(t)), None) => (t.clone(), "the uploaded scenario".to_string()),
        (None, Some(Value::String(n))) => match crate::scenarios::named(n) {
            Some(t) => (t.to_string(), format!("built-in scenario {n}")),
            None => return Err(Response::error(404, format!("no built-in scenario '{n}'"))),
        },
        (None, None) => (String::new(), "the built-in default".to_string()),
        _ => {
            return Err(Response::error(
                400,
                "give the scenario as \"text\" (a TOML text) or \"builtin\" (a name), not both",
            ))
        }
    };
    let mut s = if text.trim().is_empty() {
        Scenario::default()
    } else {
        Scenario::from_toml(&text, &origin).map_err(|e| invalid(&drillsim::error_chain(&e)))?
    };
    crate::scenarios::change(&mut s, None, &sets).map_err(|e| invalid(&format!("{e:#}")))?;
    Ok((s, doc, text))
}

/// A scenario refused: the CLI's message, the line it names (if any) and the field.
fn invalid(message: &str) -> Response {
    let line = message.find("line ").and_then(|i| {
        let digits: String = message[i + 5..]
            .chars()
            .take_while(|c| c.is_ascii_digit())
            .collect();
        digits.parse::<u64>().ok()
    });
    Response::json(422, &json!({ "error": message, "line": line }))
}

fn resolved(s: &Scenario) -> Result<Value, Response> {
    let toml = toml::to_string(s).map_err(|e| Response::error(500, e.to_string()))?;
    // Each checked field's allowed range, for the form to show beside it.
    let rules: serde_json::Map<String, Value> = drillsim::scenario::field_rules(s)
        .into_iter()
        .map(|(field, rule)| (field, Value::String(rule)))
        .collect();
    Ok(json!({ "scenario": s, "toml": toml, "rules": rules }))
}

fn create_run(req: &Request, runs: &Registry) -> Response {
    let (s, doc, _) = match scenario_of(req) {
        Ok(v) => v,
        Err(r) => return r,
    };
    let speed = match speed_of(&doc) {
        Ok(v) => v,
        Err(r) => return r,
    };
    let pause_at_s = match doc.get("pause_at_s") {
        None | Some(Value::Null) => None,
        Some(v) => match v.as_f64() {
            Some(x) if x.is_finite() && x >= 0.0 => Some(x),
            _ => return Response::error(400, format!("pause_at_s = {v}: must be a time ≥ 0 (s)")),
        },
    };
    match runs.start(s, speed, pause_at_s) {
        Ok(run) => {
            let mut v = describe(&run);
            v["columns"] = json!(streamed_columns(&run.scenario));
            Response::json(201, &v)
        }
        Err((status, message)) => Response::error(status, message),
    }
}

/// A request's `"speed"`: simulated (or record) seconds per wall second, default 1.
fn speed_of(doc: &Value) -> Result<f64, Response> {
    match doc.get("speed") {
        None | Some(Value::Null) => Ok(1.0),
        Some(v) => match v.as_f64() {
            Some(x) if x.is_finite() && x >= 0.0 => Ok(x),
            _ => Err(Response::error(
                400,
                format!("speed = {v}: must be a number ≥ 0 (0 = as fast as possible)"),
            )),
        },
    }
}

/// `POST /api/replays`: a scenario as runs take it, with `"record"` (the CSV text),
/// `"record_name"`, `"map"` (the CLI's `--map` entries), `"window"` (`START:END`) and
/// `"speed"`. Each is read by the library; its refusals are answered as the CLI gives them.
fn create_replay(req: &Request, runs: &Registry, replays: &Replays) -> Response {
    let (scenario, doc, _) = match scenario_of(req) {
        Ok(v) => v,
        Err(r) => return r,
    };
    let record = match doc.get("record") {
        Some(Value::String(t)) => t.clone().into_bytes(),
        _ => return Response::error(
            400,
            "record: give the record's CSV text as \"record\" (a header row, then a row a sample)",
        ),
    };
    let name = match doc.get("record_name") {
        None | Some(Value::Null) => "record.csv".to_string(),
        // For messages only (nothing is written): the name's plain characters.
        Some(Value::String(n)) => {
            let base = n.rsplit(['/', '\\']).next().unwrap_or_default();
            let n: String = base
                .chars()
                .filter(|c| c.is_alphanumeric() || "-_. ()".contains(*c))
                .take(80)
                .collect();
            if n.trim().is_empty() {
                "record.csv".to_string()
            } else {
                n
            }
        }
        Some(_) => return Response::error(400, "record_name: must be a text"),
    };
    let entries: Vec<String> = match doc.get("map") {
        None | Some(Value::Null) => vec![],
        Some(v) => match serde_json::from_value(v.clone()) {
            Ok(e) => e,
            Err(_) => {
                return Response::error(
                    400,
                    "map: must be a list of \"CHANNEL=COLUMN:UNIT\" texts, as --map takes them",
                )
            }
        },
    };
    let mapping = match drillsim::record::Mapping::parse(&entries) {
        Ok(m) => m,
        Err(e) => return Response::json(422, &json!({ "error": e.to_string() })),
    };
    let window = match doc.get("window") {
        None | Some(Value::Null) => drillsim::replay::Window::default(),
        Some(Value::String(w)) if w.trim().is_empty() => drillsim::replay::Window::default(),
        Some(Value::String(w)) => match drillsim::replay::Window::parse(w) {
            Ok(w) => w,
            Err(e) => return Response::json(422, &json!({ "error": format!("window {w}: {e}") })),
        },
        Some(_) => return Response::error(400, "window: must be a text START:END (s)"),
    };
    let speed = match speed_of(&doc) {
        Ok(v) => v,
        Err(r) => return r,
    };
    let job = Job {
        scenario,
        mapping,
        window,
        name,
        record,
        speed,
    };
    match replays.start(runs, job) {
        Ok(r) => Response::json(201, &r.describe()),
        Err((status, message)) => Response::json(status, &json!({ "error": message })),
    }
}

/// The columns streamed for a run's scenario.
pub fn streamed_columns(s: &Scenario) -> Vec<&'static str> {
    let mut c = STREAMED.to_vec();
    if s.observer.enabled {
        c.extend_from_slice(STREAMED_OBSERVER);
    }
    c
}

/// A run's state as JSON.
pub fn describe(run: &Run) -> Value {
    let st = run.lock();
    describe_locked(run, &st)
}

/// A run's state as JSON, its state locked by the caller.
pub fn describe_locked(run: &Run, st: &super::runs::State) -> Value {
    let s = &run.scenario;
    let mut v = json!({
        "id": run.id,
        "name": s.name,
        "description": s.description,
        "status": status_name(&st.status),
        "time_s": st.rows.last().map_or(0.0, |r| r[0]),
        "duration_s": s.simulation.duration_s,
        "rows": st.rows.len(),
        "speed": st.speed,
        "paused": st.paused,
        "pause_at_s": st.pause_at_s,
        "observer": s.observer.enabled,
        "metrics_window_s": s.simulation.metrics_window_s,
        "live_entries": st.entries,
        "steer_latency_ms": st.latencies_s.iter().map(|l| l * 1e3).collect::<Vec<_>>(),
    });
    if let Some(f) = &st.files {
        v["metrics"] = f.metrics.clone();
        v["files"] = json!(f
            .files
            .iter()
            .map(|(n, _)| *n)
            .chain(["scenario.toml"])
            .collect::<Vec<_>>());
    }
    v
}

fn steer(req: &Request, run: &Run) -> Response {
    let parsed: Result<SteerRequest, _> = serde_json::from_slice(&req.body);
    let r = match parsed {
        Ok(r) => r,
        Err(e) => return Response::error(400, format!("steer: {e}")),
    };
    match run.steer(&r) {
        Ok(at) => Response::json(200, &json!({ "at_s": at })),
        Err(message) => Response::json(422, &json!({ "error": message })),
    }
}

fn file(run: &Run, name: &str) -> Response {
    if !FILES.contains(&name) {
        return Response::error(
            404,
            format!("no file '{name}' (files: {})", FILES.join(", ")),
        );
    }
    let st = run.lock();
    let Some(f) = &st.files else {
        return Response::error(
            409,
            format!(
                "the run is {}: its files are there when it is done",
                status_name(&st.status)
            ),
        );
    };
    let body = if name == "scenario.toml" {
        Some(f.scenario_as_run.clone().into_bytes())
    } else {
        f.files
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, b)| b.clone())
    };
    let Some(body) = body else {
        return Response::error(404, format!("this run has no {name}"));
    };
    let content_type = match name.rsplit('.').next() {
        Some("csv") => "text/csv; charset=utf-8",
        Some("json") => "application/json",
        Some("png") => "image/png",
        Some("svg") => "image/svg+xml",
        _ => "text/plain; charset=utf-8",
    };
    let mut r = Response::bytes(content_type, body);
    // Pictures show in the page; the others are saved under the names a run writes.
    if !(name.ends_with(".png") || name.ends_with(".svg")) {
        r.download = Some(name.to_string());
    }
    r
}

/// Whether a status is a finished run's.
pub fn finished(s: &Status) -> bool {
    !matches!(s, Status::Running | Status::Paused)
}
