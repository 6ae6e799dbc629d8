//! External trackers: a tracker in another process (a Python/PyTorch network, say) driven
//! over the pingpong tracker protocol on its stdin and stdout.
//!
//! The protocol (version 1) is specified in `docs/tracker-protocol.md`: length-prefixed
//! little-endian frames, a versioned handshake, then one INIT or TRACK request per call, each
//! carrying the camera id, the window bounds and the events as four arrays (t_us, x, y, p),
//! each answered before the next is sent. [`serve`] is the tracker side in Rust (the reference
//! implementation, used by `pingpong tracker-server`); the Python client is
//! `pingpong.tracker` (`python/pingpong/tracker.py`).
//!
//! A tracker that exits, stops answering within its timeout or sends anything but the
//! expected reply is faulted ([`Tracker::fault`]): the process is killed and every later call
//! returns `None` without I/O, so the runner ends the run and the caller reports the message.

use std::io::{self, Read, Write};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::tracker::{Fault, Window};
use crate::{BBox, Event, Tracker};

/// The protocol version this build speaks; the handshake rejects any other.
pub const VERSION: u16 = 1;
/// First bytes of both HELLO payloads.
pub const MAGIC: [u8; 4] = *b"PPTR";

/// Message kinds: the first byte of every frame body. A reply has its request's kind
/// (HELLO -> HELLO, INIT -> INIT "ready", TRACK -> TRACK "result") or ERROR.
pub mod kind {
    pub const HELLO: u8 = 1;
    pub const INIT: u8 = 2;
    pub const TRACK: u8 = 3;
    pub const BYE: u8 = 4;
    pub const ERROR: u8 = 127;
}

/// Bytes of an INIT/TRACK body before the event arrays (so `t_us` starts 8-byte aligned).
pub const WINDOW_HEADER: usize = 56;
/// Bytes of a TRACK reply body.
pub const RESULT_LEN: usize = 56;
/// Replies are small; a longer frame means the stream is not the protocol (often a tracker
/// that prints to stdout, whose text reads as a huge length).
const MAX_REPLY: u32 = 1 << 20;
/// Requests carry events; this bounds a corrupt length on the tracker side.
const MAX_REQUEST: u32 = 1 << 30;

/// How to run an external tracker.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ExternalConfig {
    /// The program and its arguments (no shell).
    pub command: Vec<String>,
    /// How long starting and the handshake may take (ms): a network loads its weights here.
    pub startup_timeout_ms: f64,
    /// How long one INIT or TRACK reply may take (ms) before the tracker counts as hung.
    pub timeout_ms: f64,
}

/// A camera as the handshake announces it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CameraInfo {
    pub id: u8,
    pub width: u16,
    pub height: u16,
}

/// One INIT/TRACK request, decoded (the tracker side).
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    pub kind: u8,
    pub camera: u8,
    pub from_us: i64,
    pub to_us: i64,
    /// INIT: the box to initialise on; TRACK: the last output box, `None` when lost.
    pub bbox: Option<BBox>,
    pub events: Vec<Event>,
}

/// A TRACK reply, decoded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Answer {
    pub bbox: Option<BBox>,
    pub velocity_px_s: Option<[f64; 2]>,
}

/// Appends an INIT/TRACK frame (length prefix included) to `out`.
pub fn encode_window(
    out: &mut Vec<u8>,
    kind: u8,
    camera: u8,
    from_us: i64,
    to_us: i64,
    bbox: Option<BBox>,
    events: &[Event],
) {
    let n = events.len();
    let body = WINDOW_HEADER + n * 13;
    out.reserve(4 + body);
    out.extend_from_slice(&(body as u32).to_le_bytes());
    out.extend_from_slice(&[kind, camera, u8::from(bbox.is_some()), 0]);
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend_from_slice(&from_us.to_le_bytes());
    out.extend_from_slice(&to_us.to_le_bytes());
    let b = bbox.unwrap_or_default();
    for v in [b.x, b.y, b.w, b.h] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend(events.iter().flat_map(|e| e.t_us.to_le_bytes()));
    out.extend(events.iter().flat_map(|e| e.x.to_le_bytes()));
    out.extend(events.iter().flat_map(|e| e.y.to_le_bytes()));
    out.extend(events.iter().map(|e| u8::from(e.on)));
}

fn f64_at(b: &[u8], at: usize) -> f64 {
    f64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

fn i64_at(b: &[u8], at: usize) -> i64 {
    i64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

/// A message that breaks the protocol (docs/tracker-protocol.md).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProtocolError {
    #[error("window message of {len} bytes is shorter than its {WINDOW_HEADER}-byte header")]
    ShortWindow { len: usize },
    #[error("window message declares {events} events ({expected} bytes) but has {len} bytes")]
    WindowLength { events: usize, expected: usize, len: usize },
    #[error("TRACK reply has {len} bytes, expected {RESULT_LEN}")]
    ReplyLength { len: usize },
    #[error("TRACK reply box {0:?} is not finite with w, h > 0")]
    ReplyBox(BBox),
    #[error("TRACK reply velocity {0:?} is not finite")]
    ReplyVelocity([f64; 2]),
    #[error("the handshake is not a pingpong tracker HELLO (wrong kind or magic)")]
    NotHello,
    #[error("the tracker speaks protocol version {0}; this pingpong speaks version {VERSION}")]
    Version(u16),
    #[error("the HELLO JSON is not UTF-8")]
    HelloNotUtf8,
}

/// Decodes an INIT/TRACK body (without its length prefix).
pub fn decode_window(body: &[u8]) -> Result<Request, ProtocolError> {
    if body.len() < WINDOW_HEADER {
        return Err(ProtocolError::ShortWindow { len: body.len() });
    }
    let n = u32::from_le_bytes(body[4..8].try_into().expect("4 bytes")) as usize;
    if body.len() != WINDOW_HEADER + 13 * n {
        return Err(ProtocolError::WindowLength {
            events: n,
            expected: WINDOW_HEADER + 13 * n,
            len: body.len(),
        });
    }
    let (t, rest) = body[WINDOW_HEADER..].split_at(8 * n);
    let (x, rest) = rest.split_at(2 * n);
    let (y, p) = rest.split_at(2 * n);
    let u16_at = |a: &[u8], i: usize| u16::from_le_bytes([a[2 * i], a[2 * i + 1]]);
    let events = (0..n)
        .map(|i| Event {
            t_us: i64_at(t, 8 * i),
            x: u16_at(x, i),
            y: u16_at(y, i),
            on: p[i] != 0,
        })
        .collect();
    let bbox = (body[2] & 1 == 1).then(|| BBox {
        x: f64_at(body, 24),
        y: f64_at(body, 32),
        w: f64_at(body, 40),
        h: f64_at(body, 48),
    });
    Ok(Request {
        kind: body[0],
        camera: body[1],
        from_us: i64_at(body, 8),
        to_us: i64_at(body, 16),
        bbox,
        events,
    })
}

/// Appends a TRACK reply frame to `out`.
pub fn encode_answer(out: &mut Vec<u8>, a: &Answer) {
    out.extend_from_slice(&(RESULT_LEN as u32).to_le_bytes());
    let flags = u8::from(a.bbox.is_some()) | (u8::from(a.velocity_px_s.is_some()) << 1);
    out.extend_from_slice(&[kind::TRACK, flags, 0, 0, 0, 0, 0, 0]);
    let b = a.bbox.unwrap_or_default();
    let v = a.velocity_px_s.unwrap_or_default();
    for x in [b.x, b.y, b.w, b.h, v[0], v[1]] {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// Decodes a TRACK reply body; a box must be finite with a positive size, a velocity finite.
pub fn decode_answer(body: &[u8]) -> Result<Answer, ProtocolError> {
    if body.len() != RESULT_LEN {
        return Err(ProtocolError::ReplyLength { len: body.len() });
    }
    let flags = body[1];
    let bbox = (flags & 1 == 1).then(|| BBox {
        x: f64_at(body, 8),
        y: f64_at(body, 16),
        w: f64_at(body, 24),
        h: f64_at(body, 32),
    });
    if let Some(b) = bbox
        && !([b.x, b.y, b.w, b.h].iter().all(|v| v.is_finite()) && b.w > 0.0 && b.h > 0.0)
    {
        return Err(ProtocolError::ReplyBox(b));
    }
    let velocity_px_s = (flags & 2 == 2).then(|| [f64_at(body, 40), f64_at(body, 48)]);
    if let Some(v) = velocity_px_s
        && !v.iter().all(|x| x.is_finite())
    {
        return Err(ProtocolError::ReplyVelocity(v));
    }
    Ok(Answer { bbox, velocity_px_s })
}

/// A HELLO body: magic, version, reserved, then UTF-8 JSON.
fn hello_body(json: &str) -> Vec<u8> {
    let mut b = vec![kind::HELLO];
    b.extend_from_slice(&MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&0u16.to_le_bytes());
    b.extend_from_slice(json.as_bytes());
    b
}

/// Checks a HELLO body and returns its JSON text.
pub fn decode_hello(body: &[u8]) -> Result<&str, ProtocolError> {
    if body.len() < 9 || body[0] != kind::HELLO || body[1..5] != MAGIC {
        return Err(ProtocolError::NotHello);
    }
    let version = u16::from_le_bytes([body[5], body[6]]);
    if version != VERSION {
        return Err(ProtocolError::Version(version));
    }
    std::str::from_utf8(&body[9..]).map_err(|_| ProtocolError::HelloNotUtf8)
}

fn frame(body: &[u8]) -> Vec<u8> {
    let mut f = (body.len() as u32).to_le_bytes().to_vec();
    f.extend_from_slice(body);
    f
}

/// Reads one frame body; `Ok(None)` at a clean end of stream before a frame.
pub fn read_frame(r: &mut impl Read, max: u32, buf: &mut Vec<u8>) -> io::Result<Option<()>> {
    let mut len = [0u8; 4];
    match r.read_exact(&mut len) {
        Ok(()) => {}
        Err(e) if e.kind() == io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e),
    }
    let n = u32::from_le_bytes(len);
    if n == 0 || n > max {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "a frame of {n} bytes (bytes {len:02x?}) is not the protocol; a tracker must print to stderr, never stdout"
            ),
        ));
    }
    // Grown as the bytes arrive, not to the announced length: a corrupt length must not
    // allocate up to `max` before the stream turns out to be short.
    buf.clear();
    r.take(u64::from(n)).read_to_end(buf)?;
    if buf.len() < n as usize {
        return Err(io::Error::new(
            io::ErrorKind::UnexpectedEof,
            format!("a frame announced {n} bytes but the stream ended after {}", buf.len()),
        ));
    }
    Ok(Some(()))
}

/// The running process and the two threads that move its bytes, so that a hung tracker (not
/// reading, not answering) can never block the caller past its timeout.
struct Session {
    child: Child,
    command: String,
    requests: Option<Sender<Vec<u8>>>,
    spare: Receiver<Vec<u8>>,
    replies: Receiver<io::Result<Vec<u8>>>,
    timeout: Duration,
    calls: u64,
    fault: Option<String>,
}

impl Session {
    fn spawn(cfg: &ExternalConfig, cameras: &[CameraInfo], window_us: i64) -> Result<Session, String> {
        let Some((program, args)) = cfg.command.split_first() else {
            return Err("perception.tracker.command is empty: give the tracker program and its arguments".into());
        };
        let command = cfg.command.join(" ");
        let mut child = Command::new(program)
            .args(args)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| format!("cannot start the external tracker `{command}`: {e}"))?;
        let mut stdin = child.stdin.take().expect("piped");
        let mut stdout = child.stdout.take().expect("piped");
        let (requests, to_write) = mpsc::channel::<Vec<u8>>();
        let (give_back, spare) = mpsc::channel();
        std::thread::spawn(move || {
            for buf in to_write {
                if stdin.write_all(&buf).is_err() {
                    break; // the reader sees the end of the process
                }
                let _ = give_back.send(buf);
            }
        });
        let (reply, replies) = mpsc::channel();
        std::thread::spawn(move || {
            loop {
                let mut buf = Vec::new();
                let r = match read_frame(&mut stdout, MAX_REPLY, &mut buf) {
                    Ok(Some(())) => Ok(buf),
                    Ok(None) => Err(io::Error::new(io::ErrorKind::UnexpectedEof, "closed its stdout")),
                    Err(e) => Err(e),
                };
                let end = r.is_err();
                if reply.send(r).is_err() || end {
                    break;
                }
            }
        });
        let secs = |ms: f64| Duration::from_secs_f64(ms.max(0.0) * 1e-3);
        let mut s = Session {
            child,
            command,
            requests: Some(requests),
            spare,
            replies,
            timeout: secs(cfg.startup_timeout_ms),
            calls: 0,
            fault: None,
        };
        let cams: Vec<String> = cameras
            .iter()
            .map(|c| format!(r#"{{"id":{},"width":{},"height":{}}}"#, c.id, c.width, c.height))
            .collect();
        let json = format!(
            r#"{{"product":"pingpong","version":"{}","cameras":[{}],"window_us":{window_us}}}"#,
            env!("CARGO_PKG_VERSION"),
            cams.join(",")
        );
        let body = s
            .call(&frame(&hello_body(&json)), kind::HELLO, "HELLO")
            .ok_or_else(|| s.fault.clone().unwrap_or_default())?;
        let info = decode_hello(&body).map_err(|e| s.fail(format!("HELLO: {e}")))?;
        serde_json::from_str::<serde_json::Value>(info)
            .map_err(|e| s.fail(format!("HELLO: the JSON does not parse: {e}")))?;
        s.timeout = secs(cfg.timeout_ms);
        Ok(s)
    }

    /// Records the fault (the first one wins), kills the process and returns the message.
    fn fail(&mut self, why: String) -> String {
        let msg = format!("external tracker `{}`: {why}", self.command);
        let _ = self.child.kill();
        let _ = self.child.wait();
        self.requests = None;
        self.fault.get_or_insert(msg).clone()
    }

    /// A spare buffer for the next request (the writer gives written ones back).
    fn buffer(&mut self) -> Vec<u8> {
        let mut b = self.spare.try_recv().unwrap_or_default();
        b.clear();
        b
    }

    /// Sends one request frame and waits for its reply body of kind `expect`.
    fn call(&mut self, request: &[u8], expect: u8, what: &str) -> Option<Vec<u8>> {
        let mut buf = self.buffer();
        buf.extend_from_slice(request);
        self.send(buf, expect, what)
    }

    fn send(&mut self, request: Vec<u8>, expect: u8, what: &str) -> Option<Vec<u8>> {
        if self.fault.is_some() {
            return None;
        }
        // calls count the INIT/TRACK requests, as a tracker counts them
        let at = if expect == kind::HELLO {
            what.to_string()
        } else {
            self.calls += 1;
            format!("{what} (call {})", self.calls)
        };
        let sent = self.requests.as_ref().is_some_and(|r| r.send(request).is_ok());
        let reply = if sent {
            self.replies.recv_timeout(self.timeout)
        } else {
            Err(RecvTimeoutError::Disconnected)
        };
        match reply {
            Ok(Ok(body)) if body[0] == expect => Some(body),
            Ok(Ok(body)) if body[0] == kind::ERROR => {
                let text = String::from_utf8_lossy(&body[1..]).trim().to_string();
                self.fail(format!("reported an error at {at}: {text}"));
                None
            }
            Ok(Ok(body)) => {
                self.fail(format!(
                    "answered {at} with message kind {}, expected {expect}",
                    body[0]
                ));
                None
            }
            Ok(Err(e)) if e.kind() == io::ErrorKind::InvalidData => {
                self.fail(format!("broke the protocol at {at}: {e}"));
                None
            }
            Ok(Err(_)) | Err(RecvTimeoutError::Disconnected) => {
                let status = self.exit_status();
                self.fail(format!("exited ({status}) before answering {at}"));
                None
            }
            Err(RecvTimeoutError::Timeout) => {
                let ms = self.timeout.as_secs_f64() * 1e3;
                let key = if expect == kind::HELLO {
                    "startup_timeout_ms"
                } else {
                    "timeout_ms"
                };
                self.fail(format!(
                    "did not answer {at} within {ms:.0} ms (perception.tracker.{key}): hung, killed"
                ));
                None
            }
        }
    }

    /// The exit status, waiting briefly for a process that just closed its stdout.
    fn exit_status(&mut self) -> String {
        let until = Instant::now() + Duration::from_millis(500);
        loop {
            match self.child.try_wait() {
                Ok(Some(s)) => return s.to_string(),
                Ok(None) if Instant::now() < until => std::thread::sleep(Duration::from_millis(2)),
                Ok(None) => return "still running, stdout closed".into(),
                Err(e) => return format!("status unknown: {e}"),
            }
        }
    }
}

impl Drop for Session {
    /// BYE, then up to 1 s for a clean exit before the process is killed.
    fn drop(&mut self) {
        if let Some(r) = self.requests.take() {
            let _ = r.send(frame(&[kind::BYE]));
            drop(r); // closes stdin once written
            let until = Instant::now() + Duration::from_secs(1);
            while Instant::now() < until {
                if let Ok(Some(_)) = self.child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The tracker process could not be started or failed its handshake; the message names the
/// command and what went wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct StartError(pub String);

/// The [`Tracker`] of one camera; the cameras of a rig share one process.
pub struct ExternalTracker {
    session: Arc<Mutex<Session>>,
    camera: u8,
    velocity: Option<[f64; 2]>,
}

impl ExternalTracker {
    /// Starts the tracker process and completes the handshake; one tracker per camera, in
    /// the order of `cameras`. The error names the command and what went wrong.
    pub fn spawn(
        cfg: &ExternalConfig,
        cameras: &[CameraInfo],
        window_us: i64,
    ) -> Result<Vec<ExternalTracker>, StartError> {
        let session = Arc::new(Mutex::new(Session::spawn(cfg, cameras, window_us).map_err(StartError)?));
        Ok(cameras
            .iter()
            .map(|c| ExternalTracker {
                session: session.clone(),
                camera: c.id,
                velocity: None,
            })
            .collect())
    }

    /// One request and its reply's body; the session's fault (this one's or an earlier
    /// one's: the first wins) once it has one.
    fn request(&mut self, kind: u8, bbox: Option<BBox>, window: Window<'_>) -> Result<Vec<u8>, Fault> {
        let mut s = self.session.lock().expect("no panics while holding");
        let body = match s.fault {
            Some(_) => None,
            None => {
                let mut buf = s.buffer();
                encode_window(
                    &mut buf,
                    kind,
                    self.camera,
                    window.from_us,
                    window.to_us,
                    bbox,
                    window.events,
                );
                s.send(buf, kind, if kind == kind::INIT { "INIT" } else { "TRACK" })
            }
        };
        body.ok_or_else(|| {
            Fault(
                s.fault
                    .clone()
                    .expect("a request without a reply has failed the session"),
            )
        })
    }

    /// Fails the session with `why` (killing the process) and returns its fault.
    fn fail(&self, why: String) -> Fault {
        Fault(self.session.lock().expect("no panics while holding").fail(why))
    }
}

impl Tracker for ExternalTracker {
    fn name(&self) -> &'static str {
        "external"
    }

    fn init(&mut self, first: BBox, window: Window<'_>) -> Result<(), Fault> {
        self.velocity = None;
        let body = self.request(kind::INIT, Some(first), window)?;
        if body.len() != 1 {
            return Err(self.fail(format!("INIT reply has {} bytes, expected 1", body.len())));
        }
        Ok(())
    }

    fn track(&mut self, window: Window<'_>, last: Option<BBox>) -> Result<Option<BBox>, Fault> {
        self.velocity = None;
        let body = self.request(kind::TRACK, last, window)?;
        match decode_answer(&body) {
            Ok(a) => {
                self.velocity = a.velocity_px_s;
                Ok(a.bbox)
            }
            Err(e) => Err(self.fail(e.to_string())),
        }
    }

    fn velocity_px_s(&self) -> Option<[f64; 2]> {
        self.velocity
    }
}

/// The tracker side of the protocol: answers the HELLO as `name`, then serves INIT/TRACK
/// requests with `make(camera)`'s tracker per camera until BYE or the end of `input`.
pub fn serve(
    name: &str,
    mut make: impl FnMut(&CameraInfo) -> Box<dyn Tracker>,
    input: &mut impl Read,
    output: &mut impl Write,
) -> io::Result<()> {
    let bad = |m: String| io::Error::new(io::ErrorKind::InvalidData, m);
    let mut body = Vec::new();
    if read_frame(input, MAX_REQUEST, &mut body)?.is_none() {
        return Ok(());
    }
    let hello: serde_json::Value =
        serde_json::from_str(decode_hello(&body).map_err(|e| bad(e.to_string()))?).map_err(|e| bad(e.to_string()))?;
    let cameras: Vec<CameraInfo> = hello["cameras"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|c| CameraInfo {
                    id: c["id"].as_u64().unwrap_or(0) as u8,
                    width: c["width"].as_u64().unwrap_or(0) as u16,
                    height: c["height"].as_u64().unwrap_or(0) as u16,
                })
                .collect()
        })
        .unwrap_or_default();
    let mut trackers: Vec<(u8, Box<dyn Tracker>)> = cameras.iter().map(|c| (c.id, make(c))).collect();
    let name_json = serde_json::json!({ "name": name }).to_string();
    output.write_all(&frame(&hello_body(&name_json)))?;
    output.flush()?;
    let mut reply = Vec::new();
    while read_frame(input, MAX_REQUEST, &mut body)?.is_some() {
        reply.clear();
        match body[0] {
            kind::BYE => break,
            kind::INIT | kind::TRACK => {
                let w = decode_window(&body).map_err(|e| bad(e.to_string()))?;
                let Some((_, t)) = trackers.iter_mut().find(|(id, _)| *id == w.camera) else {
                    return Err(bad(format!("no camera {} was announced", w.camera)));
                };
                let window = Window::new(w.from_us, w.to_us, &w.events);
                if w.kind == kind::INIT {
                    t.init(w.bbox.unwrap_or_default(), window)
                        .map_err(|f| bad(f.to_string()))?;
                    reply.extend_from_slice(&frame(&[kind::INIT]));
                } else {
                    let bbox = t.track(window, w.bbox).map_err(|f| bad(f.to_string()))?;
                    encode_answer(
                        &mut reply,
                        &Answer {
                            bbox,
                            velocity_px_s: t.velocity_px_s(),
                        },
                    );
                }
            }
            k => return Err(bad(format!("unknown message kind {k}"))),
        }
        output.write_all(&reply)?;
        output.flush()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TrackEvents;

    fn events(n: usize) -> Vec<Event> {
        (0..n)
            .map(|i| Event {
                t_us: 1_000 + i as i64 * 7,
                x: (i * 13 % 346) as u16,
                y: (i * 5 % 260) as u16,
                on: i % 3 == 0,
            })
            .collect()
    }

    #[test]
    fn a_window_round_trips_byte_for_byte() {
        let ev = events(1_000);
        let b = BBox {
            x: 1.5,
            y: 2.25,
            w: 8.0,
            h: 6.5,
        };
        let mut f = Vec::new();
        encode_window(&mut f, kind::TRACK, 1, 990, 8_000, Some(b), &ev);
        // 4-byte prefix + 56-byte header + 13 bytes an event
        assert_eq!(f.len(), 4 + 56 + 13 * 1_000);
        assert_eq!(u32::from_le_bytes(f[..4].try_into().unwrap()) as usize, f.len() - 4);
        let w = decode_window(&f[4..]).unwrap();
        assert_eq!(
            w,
            Request {
                kind: kind::TRACK,
                camera: 1,
                from_us: 990,
                to_us: 8_000,
                bbox: Some(b),
                events: ev
            }
        );
        // no box: flag clear
        let mut g = Vec::new();
        encode_window(&mut g, kind::TRACK, 0, 0, 10, None, &[]);
        assert_eq!(decode_window(&g[4..]).unwrap().bbox, None);
    }

    #[test]
    fn truncated_or_inconsistent_windows_are_rejected() {
        let mut f = Vec::new();
        encode_window(&mut f, kind::TRACK, 0, 0, 10, None, &events(10));
        assert!(
            decode_window(&f[4..f.len() - 1])
                .unwrap_err()
                .to_string()
                .contains("declares 10 events")
        );
        assert!(decode_window(&f[4..20]).unwrap_err().to_string().contains("shorter"));
    }

    #[test]
    fn answers_round_trip_and_bad_boxes_are_refused() {
        let a = Answer {
            bbox: Some(BBox {
                x: 3.0,
                y: 4.0,
                w: 5.0,
                h: 6.0,
            }),
            velocity_px_s: Some([120.0, -40.0]),
        };
        let mut f = Vec::new();
        encode_answer(&mut f, &a);
        assert_eq!(f.len(), 4 + RESULT_LEN);
        assert_eq!(decode_answer(&f[4..]).unwrap(), a);
        let none = Answer {
            bbox: None,
            velocity_px_s: None,
        };
        let mut g = Vec::new();
        encode_answer(&mut g, &none);
        assert_eq!(decode_answer(&g[4..]).unwrap(), none);
        let mut nan = Vec::new();
        encode_answer(
            &mut nan,
            &Answer {
                bbox: Some(BBox {
                    x: f64::NAN,
                    y: 0.0,
                    w: 1.0,
                    h: 1.0,
                }),
                velocity_px_s: None,
            },
        );
        assert!(decode_answer(&nan[4..]).unwrap_err().to_string().contains("not finite"));
        assert!(
            decode_answer(&f[4..20])
                .unwrap_err()
                .to_string()
                .contains("expected 56")
        );
    }

    #[test]
    fn the_handshake_checks_magic_and_version() {
        let body = hello_body(r#"{"name":"x"}"#);
        assert_eq!(decode_hello(&body).unwrap(), r#"{"name":"x"}"#);
        let mut v2 = body.clone();
        v2[5] = 2;
        assert!(decode_hello(&v2).unwrap_err().to_string().contains("version 2"));
        let mut wrong = body;
        wrong[1] = b'X';
        assert!(decode_hello(&wrong).unwrap_err().to_string().contains("magic"));
    }

    #[test]
    fn printed_text_is_not_taken_for_a_frame() {
        let mut text: &[u8] = b"Hello from my tracker\n";
        let err = read_frame(&mut text, MAX_REPLY, &mut Vec::new()).unwrap_err();
        assert!(err.to_string().contains("stderr, never stdout"), "{err}");
    }

    #[test]
    fn a_frame_longer_than_its_stream_fails_without_allocating_its_length() {
        // fuzz/regressions/protocol/huge-length: 1 GiB announced, 4 bytes sent
        let mut input: &[u8] = &[0x00, 0x00, 0x00, 0x40, 1, 2, 3, 4];
        let mut buf = Vec::new();
        let err = read_frame(&mut input, MAX_REQUEST, &mut buf).unwrap_err();
        assert_eq!(err.kind(), io::ErrorKind::UnexpectedEof);
        assert!(
            err.to_string()
                .contains("announced 1073741824 bytes but the stream ended after 4"),
            "{err}"
        );
        assert!(buf.capacity() < 1 << 20, "{} bytes allocated", buf.capacity());
    }

    #[test]
    fn serve_answers_like_the_tracker_it_wraps() {
        // product-side frames into an in-memory tracker server, its replies decoded
        let cams = [CameraInfo {
            id: 0,
            width: 346,
            height: 260,
        }];
        let mut input = frame(&hello_body(r#"{"cameras":[{"id":0,"width":346,"height":260}]}"#));
        let first = BBox {
            x: 100.0,
            y: 80.0,
            w: 10.0,
            h: 10.0,
        };
        let ball: Vec<Event> = (0..50)
            .map(|i| Event {
                t_us: i * 100,
                x: 104 + (i % 3) as u16,
                y: 84 + (i % 4) as u16,
                on: true,
            })
            .collect();
        encode_window(&mut input, kind::INIT, 0, 0, 5_000, Some(first), &ball);
        encode_window(&mut input, kind::TRACK, 0, 0, 5_000, Some(first), &ball);
        input.extend_from_slice(&frame(&[kind::BYE]));
        let mut out = Vec::new();
        let make = |c: &CameraInfo| -> Box<dyn Tracker> {
            Box::new(crate::CentroidTracker::new(
                crate::SensorSize {
                    width: c.width,
                    height: c.height,
                },
                crate::CentroidConfig::default(),
            ))
        };
        serve("centroid", make, &mut input.as_slice(), &mut out).unwrap();
        let mut r = out.as_slice();
        let mut body = Vec::new();
        read_frame(&mut r, MAX_REPLY, &mut body).unwrap();
        assert!(decode_hello(&body).unwrap().contains("centroid"));
        read_frame(&mut r, MAX_REPLY, &mut body).unwrap();
        assert_eq!(body, [kind::INIT]);
        read_frame(&mut r, MAX_REPLY, &mut body).unwrap();
        let mut direct = make(&cams[0]);
        direct.init_events(first, &ball);
        assert_eq!(
            decode_answer(&body).unwrap().bbox,
            direct.track_events(&ball, Some(first))
        );
        assert!(read_frame(&mut r, MAX_REPLY, &mut body).unwrap().is_none());
    }
}
