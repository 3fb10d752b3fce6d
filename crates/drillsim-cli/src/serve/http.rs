//! A small HTTP/1.1 server side over std's TCP: one request per connection, its head and
//! body read under a deadline and size caps, the answer written with a write timeout. The
//! console needs no keep-alive, TLS or chunked uploads, so every limit lives here.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

/// A request body to `POST /api/replays`: a record in a JSON document (bytes).
pub const MAX_RECORD_BODY: usize = 8 * 1024 * 1024;

/// The largest body a request to `path` may have.
pub fn max_body(path: &str) -> usize {
    if path == "/api/replays" {
        MAX_RECORD_BODY
    } else {
        MAX_BODY
    }
}

/// The request line and headers together (bytes).
pub const MAX_HEAD: usize = 16 * 1024;
/// A request body: a scenario file or a JSON document (bytes).
pub const MAX_BODY: usize = 1024 * 1024;
/// The whole request must arrive within this (slow clients are answered 408).
pub const REQUEST_DEADLINE: Duration = Duration::from_secs(10);
/// One write of the answer (a client that stops reading is dropped).
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(10);

/// A parsed request.
pub struct Request {
    pub method: String,
    /// The path, percent-decoded, without the query.
    pub path: String,
    /// The query's `key=value` pairs, percent-decoded.
    pub query: Vec<(String, String)>,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Request {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(name))
            .map(|(_, v)| v.as_str())
    }

    pub fn param(&self, name: &str) -> Option<&str> {
        self.query
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
}

/// An answer.
pub struct Response {
    pub status: u16,
    pub content_type: &'static str,
    pub body: Vec<u8>,
    /// A file name: the browser saves the body under it.
    pub download: Option<String>,
}

impl Response {
    pub fn json(status: u16, value: &serde_json::Value) -> Response {
        Response {
            status,
            content_type: "application/json",
            body: serde_json::to_vec(value).expect("JSON serialises"),
            download: None,
        }
    }

    /// `{"error": message}` with the status.
    pub fn error(status: u16, message: impl Into<String>) -> Response {
        Response::json(status, &serde_json::json!({ "error": message.into() }))
    }

    pub fn bytes(content_type: &'static str, body: Vec<u8>) -> Response {
        Response {
            status: 200,
            content_type,
            body,
            download: None,
        }
    }
}

/// Why a request was not read: the status and message to answer.
pub struct Refusal(pub u16, pub String);

/// Reads one request under the deadline and the caps. `upload` is asked before a body is
/// read (the cap on uploads at once): it answers a refusal or a guard held while reading.
pub fn read_request<G>(
    stream: &mut TcpStream,
    upload: impl FnOnce(usize) -> Result<G, Refusal>,
) -> Result<(Request, Option<G>), Refusal> {
    let start = Instant::now();
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 4096];
    let head_end = loop {
        if let Some(i) = find(&buf, b"\r\n\r\n") {
            break i;
        }
        if buf.len() > MAX_HEAD {
            return Err(Refusal(431, format!("request head over {MAX_HEAD} bytes")));
        }
        let n = read_some(stream, &mut chunk, start)?;
        if n == 0 {
            return Err(Refusal(
                400,
                "connection closed before the request ended".into(),
            ));
        }
        buf.extend_from_slice(&chunk[..n]);
    };
    let head = std::str::from_utf8(&buf[..head_end])
        .map_err(|_| Refusal(400, "request head is not UTF-8".into()))?;
    let mut lines = head.split("\r\n");
    let line = lines.next().unwrap_or("");
    let mut parts = line.split(' ');
    let (method, target, version) = (parts.next(), parts.next(), parts.next());
    let (Some(method), Some(target), Some(version)) = (method, target, version) else {
        return Err(Refusal(400, format!("bad request line '{}'", cut(line))));
    };
    if !version.starts_with("HTTP/1.") {
        return Err(Refusal(
            505,
            format!("HTTP version '{}' not supported", cut(version)),
        ));
    }
    let mut headers = vec![];
    for l in lines {
        let Some((k, v)) = l.split_once(':') else {
            return Err(Refusal(400, format!("bad header line '{}'", cut(l))));
        };
        headers.push((k.trim().to_string(), v.trim().to_string()));
    }
    let (path, query) = target.split_once('?').unwrap_or((target, ""));
    let path =
        decode(path).ok_or_else(|| Refusal(400, "bad percent-encoding in the path".into()))?;
    let query = query
        .split('&')
        .filter(|p| !p.is_empty())
        .map(|p| {
            let (k, v) = p.split_once('=').unwrap_or((p, ""));
            Some((decode(k)?, decode(v)?))
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| Refusal(400, "bad percent-encoding in the query".into()))?;
    let mut req = Request {
        method: method.to_string(),
        path,
        query,
        headers,
        body: vec![],
    };
    if req
        .header("transfer-encoding")
        .is_some_and(|v| !v.eq_ignore_ascii_case("identity"))
    {
        return Err(Refusal(
            411,
            "chunked uploads are not accepted: send Content-Length".into(),
        ));
    }
    let length = match req.header("content-length") {
        None => 0,
        Some(v) => v
            .parse::<usize>()
            .map_err(|_| Refusal(400, format!("Content-Length '{}' is not a number", cut(v))))?,
    };
    let limit = max_body(&req.path);
    if length > limit {
        return Err(Refusal(
            413,
            format!("the upload is {length} bytes, over the limit of {limit} bytes"),
        ));
    }
    let mut guard = None;
    if length > 0 {
        guard = Some(upload(length)?);
        let mut body = buf[head_end + 4..].to_vec();
        while body.len() < length {
            let n = read_some(stream, &mut chunk, start)?;
            if n == 0 {
                return Err(Refusal(
                    400,
                    "connection closed before the body ended".into(),
                ));
            }
            body.extend_from_slice(&chunk[..n]);
        }
        body.truncate(length);
        req.body = body;
    }
    Ok((req, guard))
}

/// One read, with what is left of the deadline as its timeout.
fn read_some(stream: &mut TcpStream, chunk: &mut [u8], start: Instant) -> Result<usize, Refusal> {
    let left = REQUEST_DEADLINE.saturating_sub(start.elapsed());
    let slow = || {
        Refusal(
            408,
            format!(
                "the request did not arrive within {} s",
                REQUEST_DEADLINE.as_secs()
            ),
        )
    };
    if left.is_zero() {
        return Err(slow());
    }
    let _ = stream.set_read_timeout(Some(left));
    match stream.read(chunk) {
        Ok(n) => Ok(n),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
            ) =>
        {
            Err(slow())
        }
        Err(e) => Err(Refusal(400, format!("reading the request: {e}"))),
    }
}

fn find(hay: &[u8], needle: &[u8]) -> Option<usize> {
    hay.windows(needle.len()).position(|w| w == needle)
}

/// At most 80 characters of a client's text, for a message.
fn cut(text: &str) -> String {
    text.chars().take(80).collect()
}

/// Percent-decoding (and `+` as a space in the query's manner); None if malformed or not UTF-8.
pub fn decode(text: &str) -> Option<String> {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'%' => {
                let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
                out.push(u8::from_str_radix(hex, 16).ok()?);
                i += 3;
            }
            b'+' => {
                out.push(b' ');
                i += 1;
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).ok()
}

pub fn reason(status: u16) -> &'static str {
    match status {
        200 => "OK",
        201 => "Created",
        400 => "Bad Request",
        401 => "Unauthorized",
        404 => "Not Found",
        405 => "Method Not Allowed",
        408 => "Request Timeout",
        409 => "Conflict",
        411 => "Length Required",
        413 => "Content Too Large",
        422 => "Unprocessable Content",
        429 => "Too Many Requests",
        431 => "Request Header Fields Too Large",
        503 => "Service Unavailable",
        505 => "HTTP Version Not Supported",
        _ => "Error",
    }
}

/// Writes the answer and closes the connection's sending side.
pub fn write_response(stream: &mut TcpStream, r: &Response) {
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    let mut head = format!(
        "HTTP/1.1 {} {}\r\nContent-Type: {}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nConnection: close\r\n",
        r.status,
        reason(r.status),
        r.content_type,
        r.body.len()
    );
    if let Some(name) = &r.download {
        head += &format!("Content-Disposition: attachment; filename=\"{name}\"\r\n");
    }
    if r.status == 503 || r.status == 429 {
        head += "Retry-After: 2\r\n";
    }
    head += "\r\n";
    let _ = stream
        .write_all(head.as_bytes())
        .and_then(|_| stream.write_all(&r.body))
        .and_then(|_| stream.flush());
    let _ = stream.shutdown(std::net::Shutdown::Write);
}

/// Starts a Server-Sent Events stream on the connection.
pub fn start_events(stream: &mut TcpStream) -> std::io::Result<()> {
    let _ = stream.set_write_timeout(Some(WRITE_TIMEOUT));
    stream.write_all(
        b"HTTP/1.1 200 OK\r\nContent-Type: text/event-stream\r\nCache-Control: no-store\r\nX-Accel-Buffering: no\r\nConnection: close\r\n\r\n",
    )?;
    stream.flush()
}

/// One event of the stream.
pub fn send_event(stream: &mut TcpStream, name: &str, data: &str) -> std::io::Result<()> {
    stream.write_all(format!("event: {name}\ndata: {data}\n\n").as_bytes())?;
    stream.flush()
}
