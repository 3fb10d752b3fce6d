//! `drillsim serve`: a driller's console in the browser (docs/serve.md). One page (the
//! files of `page/`, built into the binary) and a JSON API over the library's step API:
//! runs live, paced, steered by schedule entries, streamed by Server-Sent Events.
//!
//! Threads: one accepts connections and hands them to a bounded queue (full: 503 at once);
//! a few workers read each request under a deadline and caps (`http`) and answer it
//! (`api`); a stream gets a thread of its own for as long as the page listens; each run
//! is a thread (`runs`).

mod api;
mod http;
mod runs;
mod sweeps;

use http::{Refusal, Response};
use runs::Registry;
use std::net::{IpAddr, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// Workers reading and answering requests.
const WORKERS: usize = 8;
/// Connections accepted and waiting for a worker; beyond, 503 at once.
const QUEUE: usize = 64;
/// Request bodies being read at once; beyond, 429.
const MAX_UPLOADS: usize = 8;
/// Streams open at once (each a thread).
const MAX_STREAMS: usize = 64;
/// A stream sends a comment line when idle this long: a closed page is found by it.
const KEEP_ALIVE: Duration = Duration::from_millis(500);

pub struct Options {
    pub port: u16,
    pub listen: IpAddr,
    pub max_runs: usize,
    /// Precomputed sweep folders to show (`--sweeps DIR`).
    pub sweeps: Option<std::path::PathBuf>,
}

struct Server {
    runs: Registry,
    token: Option<String>,
    uploads: AtomicUsize,
    streams: AtomicUsize,
    sweeps: Option<std::path::PathBuf>,
}

pub fn serve(o: &Options) -> anyhow::Result<()> {
    if o.max_runs == 0 {
        anyhow::bail!("--max-runs 0: at least one simulation must be allowed to run");
    }
    if let Some(d) = &o.sweeps {
        if !d.is_dir() {
            anyhow::bail!("--sweeps {}: not a folder", d.display());
        }
    }
    let addr = SocketAddr::new(o.listen, o.port);
    let listener =
        TcpListener::bind(addr).map_err(|e| anyhow::anyhow!("cannot listen on {addr}: {e}"))?;
    let local = listener.local_addr()?;
    // A page that closes mid-answer must not end the server (the binary restores SIGPIPE's
    // default for the other commands).
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to ignore; no handler runs.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
    }
    let token = (!o.listen.is_loopback()).then(new_token).transpose()?;
    let shown = match local.ip() {
        IpAddr::V6(ip) => format!("[{ip}]:{}", local.port()),
        IpAddr::V4(ip) => format!("{ip}:{}", local.port()),
    };
    // Written, not printed: a closed standard output (a test that read the address and
    // went) must not stop the server.
    let say = |line: String| {
        use std::io::Write;
        let mut out = std::io::stdout();
        let _ = writeln!(out, "{line}").and_then(|_| out.flush());
    };
    match &token {
        None => say(format!("drillsim serve: http://{shown}/")),
        Some(t) => {
            eprintln!(
                "warning: listening on {} — reachable from other machines; every request needs the token below",
                o.listen
            );
            say(format!("drillsim serve: http://{shown}/?token={t}"));
            say(format!("token: {t}"));
        }
    }
    say("(Ctrl-C stops the server; docs/serve.md describes the page and the API)".into());
    let server = Arc::new(Server {
        runs: Registry::new(o.max_runs),
        token,
        uploads: AtomicUsize::new(0),
        streams: AtomicUsize::new(0),
        sweeps: o.sweeps.clone(),
    });
    let (tx, rx) = mpsc::sync_channel::<TcpStream>(QUEUE);
    let rx = Arc::new(Mutex::new(rx));
    for k in 0..WORKERS {
        let (rx, server) = (rx.clone(), server.clone());
        std::thread::Builder::new()
            .name(format!("worker-{k}"))
            .spawn(move || loop {
                let next = rx.lock().unwrap_or_else(|p| p.into_inner()).recv();
                match next {
                    Ok(stream) => connection(&server, stream),
                    Err(_) => return,
                }
            })?;
    }
    for stream in listener.incoming() {
        let Ok(mut stream) = stream else { continue };
        if let Err(mpsc::TrySendError::Full(s)) = tx.try_send(stream.try_clone()?) {
            drop(s);
            let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
            http::write_response(
                &mut stream,
                &Response::error(503, "busy: too many requests waiting; try again shortly"),
            );
        }
    }
    Ok(())
}

/// 32 hex digits from the system's random source.
fn new_token() -> anyhow::Result<String> {
    use std::io::Read;
    let mut b = [0u8; 16];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| f.read_exact(&mut b))
        .map_err(|e| anyhow::anyhow!("cannot make a token from /dev/urandom: {e}"))?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// Counts a body being read until dropped.
struct UploadSlot<'a>(&'a AtomicUsize);

impl Drop for UploadSlot<'_> {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::SeqCst);
    }
}

/// One connection: one request, one answer (or a stream handed to its own thread).
fn connection(server: &Arc<Server>, mut stream: TcpStream) {
    let read = http::read_request(&mut stream, |_| {
        if server.uploads.fetch_add(1, Ordering::SeqCst) >= MAX_UPLOADS {
            server.uploads.fetch_sub(1, Ordering::SeqCst);
            return Err(Refusal(
                429,
                format!("busy: {MAX_UPLOADS} uploads are being received; try again shortly"),
            ));
        }
        Ok(UploadSlot(&server.uploads))
    });
    let (req, slot) = match read {
        Ok(v) => v,
        Err(Refusal(status, message)) => {
            http::write_response(&mut stream, &Response::error(status, message));
            return;
        }
    };
    drop(slot);
    if let Some(r) = refused(server, &req) {
        http::write_response(&mut stream, &r);
        return;
    }
    let segments: Vec<&str> = req.path.trim_start_matches('/').split('/').collect();
    if let ("GET", ["api", "runs", id, "stream"]) = (req.method.as_str(), segments.as_slice()) {
        let run = id.parse::<u64>().ok().and_then(|i| server.runs.get(i));
        let Some(run) = run else {
            http::write_response(&mut stream, &Response::error(404, format!("no run '{id}'")));
            return;
        };
        if server.streams.fetch_add(1, Ordering::SeqCst) >= MAX_STREAMS {
            server.streams.fetch_sub(1, Ordering::SeqCst);
            http::write_response(
                &mut stream,
                &Response::error(503, format!("busy: {MAX_STREAMS} streams are open")),
            );
            return;
        }
        let from = req.param("from").and_then(|f| f.parse().ok()).unwrap_or(0);
        run.streams.fetch_add(1, Ordering::SeqCst);
        let spawned = std::thread::Builder::new()
            .name(format!("stream-{}", run.id))
            .spawn({
                let (run, server) = (run.clone(), server.clone());
                move || {
                    stream_run(&run, stream, from);
                    server.streams.fetch_sub(1, Ordering::SeqCst);
                    close_stream(&run);
                }
            });
        if spawned.is_err() {
            server.streams.fetch_sub(1, Ordering::SeqCst);
            close_stream(&run);
        }
        return;
    }
    let answer = api::handle(&req, &server.runs, server.sweeps.as_deref());
    http::write_response(&mut stream, &answer);
}

/// A stream ended: the run is cancelled when it was the last one and the run goes on (its
/// page closed).
fn close_stream(run: &runs::Run) {
    if run.streams.fetch_sub(1, Ordering::SeqCst) == 1 && !api::finished(&run.lock().status) {
        run.cancel.store(true, Ordering::SeqCst);
        run.changed.notify_all();
    }
}

/// Requests refused whatever the route: a name with `..` (or `.`, `\`, a NUL) in the path,
/// a missing token.
fn refused(server: &Server, req: &http::Request) -> Option<Response> {
    let bad = req
        .path
        .split('/')
        .any(|s| s == ".." || s == "." || s.contains('\\') || s.contains('\0'));
    if bad || !req.path.starts_with('/') {
        return Some(Response::error(
            400,
            format!(
                "path '{}' refused: names may not contain '..', '.', '\\' or NUL",
                req.path.escape_default()
            ),
        ));
    }
    if let Some(token) = &server.token {
        let given = req.param("token").map(str::to_string).or_else(|| {
            req.header("authorization")
                .and_then(|a| a.strip_prefix("Bearer "))
                .map(str::to_string)
        });
        if given.as_deref() != Some(token.as_str()) {
            return Some(Response::error(
                401,
                "this server needs its token: ?token=… or an 'Authorization: Bearer …' header (printed at start-up)",
            ));
        }
    }
    None
}

/// Sends a run's rows, events and status to a page until the run ends or the page goes.
fn stream_run(run: &runs::Run, mut stream: TcpStream, from: usize) {
    if http::start_events(&mut stream).is_err() {
        return;
    }
    let columns = api::streamed_columns(&run.scenario);
    let index: Vec<usize> = columns.iter().map(|c| drillsim::sim::column(c)).collect();
    let head = serde_json::json!({
        "columns": columns,
        "duration_s": run.scenario.simulation.duration_s,
        "observer": run.scenario.observer.enabled,
    });
    if http::send_event(&mut stream, "columns", &head.to_string()).is_err() {
        return;
    }
    let (mut sent_rows, mut sent_events, mut sent_status) = (from, 0, String::new());
    let mut last_write = Instant::now();
    loop {
        let st = run.lock();
        let st = if st.rows.len() == sent_rows
            && st.events.len() == sent_events
            && runs::status_name(&st.status) == sent_status
        {
            run.changed
                .wait_timeout(st, Duration::from_millis(50))
                .unwrap_or_else(|p| p.into_inner())
                .0
        } else {
            st
        };
        // Rows as columns of numbers, at most 5000 a message.
        let end = st.rows.len().min(sent_rows + 5000);
        let rows: Vec<Vec<f64>> = st.rows[sent_rows.min(end)..end]
            .iter()
            .map(|r| index.iter().map(|&i| r[i]).collect())
            .collect();
        let events: Vec<serde_json::Value> = st.events[sent_events..]
            .iter()
            .map(
                |e| serde_json::json!({ "t": e.time_s, "kind": e.kind.name(), "detail": e.detail }),
            )
            .collect();
        let status = runs::status_name(&st.status);
        let done = api::finished(&st.status) && end == st.rows.len();
        let t = st.rows.last().map_or(0.0, |r| r[0]);
        let summary = done.then(|| api::describe_locked(run, &st));
        drop(st);
        let mut out = Ok(());
        if !rows.is_empty() {
            out = out.and_then(|_| {
                http::send_event(
                    &mut stream,
                    "rows",
                    &serde_json::json!({ "from": sent_rows, "rows": rows }).to_string(),
                )
            });
            sent_rows = end;
        }
        if !events.is_empty() {
            out = out.and_then(|_| {
                http::send_event(
                    &mut stream,
                    "events",
                    &serde_json::Value::from(events.clone()).to_string(),
                )
            });
            sent_events += events.len();
        }
        if status != sent_status {
            out = out.and_then(|_| {
                http::send_event(
                    &mut stream,
                    "status",
                    &serde_json::json!({ "status": status, "time_s": t }).to_string(),
                )
            });
            sent_status = status;
        }
        if let Some(summary) = summary {
            let _ = out.and_then(|_| http::send_event(&mut stream, "done", &summary.to_string()));
            return;
        }
        let wrote = !rows.is_empty() || !events.is_empty();
        if !wrote && last_write.elapsed() >= KEEP_ALIVE {
            use std::io::Write;
            out = out.and_then(|_| {
                stream
                    .write_all(b": alive\n\n")
                    .and_then(|_| stream.flush())
            });
        }
        if wrote || last_write.elapsed() >= KEEP_ALIVE {
            last_write = Instant::now();
        }
        if out.is_err() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(path: &str, query: &[(&str, &str)], headers: &[(&str, &str)]) -> http::Request {
        http::Request {
            method: "GET".into(),
            path: path.into(),
            query: query
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            headers: headers
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect(),
            body: vec![],
        }
    }

    /// Off loopback every request needs the token (query or bearer header); a name with
    /// `..` is refused whatever the token.
    #[test]
    fn the_token_is_needed_off_loopback_and_dot_dot_always_refused() {
        let s = Server {
            runs: Registry::new(1),
            token: Some("abc".into()),
            uploads: AtomicUsize::new(0),
            streams: AtomicUsize::new(0),
            sweeps: None,
        };
        assert_eq!(
            refused(&s, &get("/api/health", &[], &[])).map(|r| r.status),
            Some(401)
        );
        assert_eq!(
            refused(&s, &get("/api/health", &[("token", "abd")], &[])).map(|r| r.status),
            Some(401)
        );
        assert!(refused(&s, &get("/api/health", &[("token", "abc")], &[])).is_none());
        assert!(refused(&s, &get("/", &[], &[("Authorization", "Bearer abc")])).is_none());
        let r = refused(&s, &get("/api/runs/1/files/../x", &[("token", "abc")], &[]));
        assert_eq!(r.map(|r| r.status), Some(400));
        let open = Server { token: None, ..s };
        assert!(refused(&open, &get("/api/health", &[], &[])).is_none());
    }
}
