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
mod replays;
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
    replays: replays::Replays,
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
        replays: replays::Replays::new(),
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
    if let ("GET", ["api", kind @ ("runs" | "replays"), id, "stream"]) =
        (req.method.as_str(), segments.as_slice())
    {
        let id_num = id.parse::<u64>().ok();
        let source: Option<Arc<dyn Streamed>> = match *kind {
            "runs" => id_num
                .and_then(|i| server.runs.get(i))
                .map(|r| r as Arc<dyn Streamed>),
            _ => id_num
                .and_then(|i| server.replays.get(i))
                .map(|r| r as Arc<dyn Streamed>),
        };
        let Some(source) = source else {
            let what = if *kind == "runs" { "run" } else { "replay" };
            http::write_response(
                &mut stream,
                &Response::error(404, format!("no {what} '{id}'")),
            );
            return;
        };
        let from = req.param("from").and_then(|f| f.parse().ok()).unwrap_or(0);
        open_stream(server, source, stream, from);
        return;
    }
    let answer = api::handle(
        &req,
        &server.runs,
        &server.replays,
        server.sweeps.as_deref(),
    );
    http::write_response(&mut stream, &answer);
}

/// A stream on its own thread, counted against the streams' cap; when it ends and was the
/// last one on its source, the source is told (a running run or replay is cancelled: its
/// page closed).
fn open_stream(
    server: &Arc<Server>,
    source: Arc<dyn Streamed>,
    mut stream: TcpStream,
    from: usize,
) {
    if server.streams.fetch_add(1, Ordering::SeqCst) >= MAX_STREAMS {
        server.streams.fetch_sub(1, Ordering::SeqCst);
        http::write_response(
            &mut stream,
            &Response::error(503, format!("busy: {MAX_STREAMS} streams are open")),
        );
        return;
    }
    source.streams().fetch_add(1, Ordering::SeqCst);
    let spawned = std::thread::Builder::new()
        .name(format!("stream-{}", source.label()))
        .spawn({
            let (source, server) = (source.clone(), server.clone());
            move || {
                send_stream(source.as_ref(), stream, from);
                server.streams.fetch_sub(1, Ordering::SeqCst);
                close_stream(source.as_ref());
            }
        });
    if spawned.is_err() {
        server.streams.fetch_sub(1, Ordering::SeqCst);
        close_stream(source.as_ref());
    }
}

/// A stream ended: the source is cancelled when it was the last one and the source goes on.
fn close_stream(source: &dyn Streamed) {
    if source.streams().fetch_sub(1, Ordering::SeqCst) == 1 {
        source.last_stream_closed();
    }
}

/// What a stream sends: a live run's or a replay's rows, events, status and last answer.
pub trait Streamed: Send + Sync {
    /// For the stream's thread name.
    fn label(&self) -> String;
    /// The streams open on it.
    fn streams(&self) -> &AtomicUsize;
    /// The first message (`columns`): the names of the rows' columns and what a page needs
    /// before them.
    fn head(&self) -> serde_json::Value;
    /// What is new beyond `rows` rows, `events` events and the status `status`, waiting a
    /// little (at most 50 ms) when nothing is.
    fn news(&self, rows: usize, events: usize, status: &str) -> News;
    /// The last stream closed: cancel if still running.
    fn last_stream_closed(&self);
}

/// What is new for a stream.
pub struct News {
    /// Rows from the ones sent on, the streamed columns only (at most `NEWS_ROWS`).
    pub rows: Vec<Vec<f64>>,
    pub events: Vec<serde_json::Value>,
    pub status: String,
    /// The time of the last row.
    pub time_s: f64,
    /// The last answer, when the source is over and every row has been sent.
    pub done: Option<serde_json::Value>,
}

/// Rows a message at most.
pub const NEWS_ROWS: usize = 5000;

/// Rows `from..` (at most `NEWS_ROWS`), their columns at `index`.
pub fn rows_from<const N: usize>(rows: &[[f64; N]], from: usize, index: &[usize]) -> Vec<Vec<f64>> {
    let end = rows.len().min(from + NEWS_ROWS);
    rows[from.min(end)..end]
        .iter()
        .map(|r| index.iter().map(|&i| r[i]).collect())
        .collect()
}

/// The rows, events and status of a source's state.
type Feed<'a, const N: usize> = (&'a [[f64; N]], &'a [drillsim::sim::Event], &'a runs::Status);

/// What is new in a source's state `st` (`feed` finds its rows, events and status) beyond
/// `sent` (rows, events, status), waiting for a change (at most 50 ms) when nothing is;
/// the rows' columns at `index`, the time `t0` before any row, and `done`'s answer when the
/// source is over and every row sent.
fn news_of<T, const N: usize>(
    changed: &std::sync::Condvar,
    st: std::sync::MutexGuard<'_, T>,
    feed: impl Fn(&T) -> Feed<'_, N>,
    sent: (usize, usize, &str),
    (index, t0): (&[usize], f64),
    done: impl FnOnce(&T) -> serde_json::Value,
) -> News {
    let (rows, events, status) = sent;
    let (r, e, s) = feed(&st);
    let idle = r.len() == rows && e.len() == events && runs::status_name(s) == status;
    let st = if idle {
        changed
            .wait_timeout(st, Duration::from_millis(50))
            .unwrap_or_else(|p| p.into_inner())
            .0
    } else {
        st
    };
    let (r, e, s) = feed(&st);
    let new_rows = rows_from(r, rows, index);
    let over = api::finished(s) && rows + new_rows.len() >= r.len();
    News {
        rows: new_rows,
        events: events_from(e, events),
        status: runs::status_name(s),
        time_s: r.last().map_or(t0, |row| row[0]),
        done: over.then(|| done(&st)),
    }
}

/// Events `from..` as the page reads them.
pub fn events_from(events: &[drillsim::sim::Event], from: usize) -> Vec<serde_json::Value> {
    events[from.min(events.len())..]
        .iter()
        .map(|e| serde_json::json!({ "t": e.time_s, "kind": e.kind.name(), "detail": e.detail }))
        .collect()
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

/// Sends a source's rows, events and status to a page until it ends or the page goes.
fn send_stream(source: &dyn Streamed, mut stream: TcpStream, from: usize) {
    if http::start_events(&mut stream).is_err() {
        return;
    }
    if http::send_event(&mut stream, "columns", &source.head().to_string()).is_err() {
        return;
    }
    let (mut sent_rows, mut sent_events, mut sent_status) = (from, 0, String::new());
    let mut last_write = Instant::now();
    loop {
        let news = source.news(sent_rows, sent_events, &sent_status);
        let mut out = Ok(());
        if !news.rows.is_empty() {
            out = out.and_then(|_| {
                http::send_event(
                    &mut stream,
                    "rows",
                    &serde_json::json!({ "from": sent_rows, "rows": news.rows }).to_string(),
                )
            });
            sent_rows += news.rows.len();
        }
        if !news.events.is_empty() {
            out = out.and_then(|_| {
                http::send_event(
                    &mut stream,
                    "events",
                    &serde_json::Value::from(news.events.clone()).to_string(),
                )
            });
            sent_events += news.events.len();
        }
        if news.status != sent_status {
            out = out.and_then(|_| {
                http::send_event(
                    &mut stream,
                    "status",
                    &serde_json::json!({ "status": news.status, "time_s": news.time_s })
                        .to_string(),
                )
            });
            sent_status = news.status;
        }
        if let Some(done) = news.done {
            let _ = out.and_then(|_| http::send_event(&mut stream, "done", &done.to_string()));
            return;
        }
        let wrote = !news.rows.is_empty() || !news.events.is_empty();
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

impl Streamed for runs::Run {
    fn label(&self) -> String {
        format!("run-{}", self.id)
    }
    fn streams(&self) -> &AtomicUsize {
        &self.streams
    }
    fn head(&self) -> serde_json::Value {
        serde_json::json!({
            "columns": api::streamed_columns(&self.scenario),
            "duration_s": self.scenario.simulation.duration_s,
            "observer": self.scenario.observer.enabled,
        })
    }
    fn news(&self, rows: usize, events: usize, status: &str) -> News {
        let index: Vec<usize> = api::streamed_columns(&self.scenario)
            .iter()
            .map(|c| drillsim::sim::column(c))
            .collect();
        news_of(
            &self.changed,
            self.lock(),
            |st| (&st.rows[..], &st.events[..], &st.status),
            (rows, events, status),
            (&index, 0.0),
            |st| api::describe_locked(self, st),
        )
    }
    fn last_stream_closed(&self) {
        if !api::finished(&self.lock().status) {
            self.cancel.store(true, Ordering::SeqCst);
            self.changed.notify_all();
        }
    }
}

impl Streamed for replays::ReplayRun {
    fn label(&self) -> String {
        format!("replay-{}", self.id)
    }
    fn streams(&self) -> &AtomicUsize {
        &self.streams
    }
    fn head(&self) -> serde_json::Value {
        self.describe()
    }
    fn news(&self, rows: usize, events: usize, status: &str) -> News {
        news_of(
            &self.changed,
            self.lock(),
            |st| (&st.rows[..], &st.events[..], &st.status),
            (rows, events, status),
            (&self.index(), self.span.0),
            |st| self.describe_locked(st),
        )
    }
    fn last_stream_closed(&self) {
        if self.lock().status == runs::Status::Running {
            self.cancel.store(true, Ordering::SeqCst);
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
            replays: replays::Replays::new(),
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
