//! The team room over a WebSocket: `GET /api/teams/{id}/room`.
//!
//! The handshake is an ordinary request: the session cookie says who is calling (a
//! member of the team, or the class's staff, who watch; another team's id answers 404
//! before any upgrade), and its `Origin` must be this server's (a page elsewhere cannot
//! open a room with the student's cookie; a WebSocket is not subject to CORS).
//!
//! Then, as JSON text messages:
//! - the server sends `{"type": "snapshot", …}` first (the room's whole state, with
//!   `you`: this connection), then `{"type": "event", …}` for every change, each with
//!   the room's `version`; it sends a new snapshot when events were lost, and whenever
//!   the client asks (`{"type": "snapshot"}`);
//! - the client sends actions (`params`, `view`, `draft`, `note`, `focus`, `hand`,
//!   `ping`; `dynlab_classroom::Action`), each optionally with a `ref` number that the
//!   server's `{"type": "ack", "ref", "version"}` or `{"type": "error", "ref", "error",
//!   "field"}` names, so the client knows which queued draft is stored.
//!
//! Bounds: a message is at most [`MAX_MESSAGE`] bytes (the connection closes on a larger
//! one); a connection may send [`RATE_BURST`] messages at once and [`RATE_PER_S`] a
//! second after that (past it each message is refused with an error naming the limit,
//! and a connection that keeps on is closed); every message is authorised again (the
//! session live, the student still in the team). The server pings every
//! [`PING_EVERY`], which keeps a quiet connection within the server's idle timeout.

use crate::ClassState;
use crate::error::from_classroom;
use crate::session::AsStaff;
use crate::session::{AsAnyone, Id};
use axum::extract::State;
use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket, WebSocketUpgrade};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::Response;
use dynlab_classroom::{
    Action, AssignmentEvents, Change, Classroom, Error, Room, RoomEvents, RoomSnapshot, Staff,
};
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// The largest message a client may send, in bytes.
pub const MAX_MESSAGE: usize = 8 * 1024;
/// Messages a connection may send at once.
pub const RATE_BURST: f64 = 30.0;
/// Messages a connection may send per second, sustained.
pub const RATE_PER_S: f64 = 10.0;
/// Messages past the rate after which the connection is closed.
const RATE_STRIKES: u32 = 100;
/// A connection's read buffer (tungstenite's default is 128 KiB: 400 connections
/// would hold 50 MiB for messages of at most [`MAX_MESSAGE`]).
const READ_BUFFER: usize = 16 * 1024;
/// What may wait unwritten to a client that does not read (a snapshot of a room with
/// every note fits); past it the connection fails, and the room goes on.
const MAX_WRITE_BUFFER: usize = 4 * 1024 * 1024;
/// How often the server pings.
pub const PING_EVERY: Duration = Duration::from_secs(15);

/// `GET /api/teams/{id}/room`: the WebSocket of a team's room.
pub async fn room(
    State(state): State<ClassState>,
    AsAnyone(caller): AsAnyone,
    Id(team_id): Id,
    headers: HeaderMap,
    upgrade: WebSocketUpgrade,
) -> Response {
    if let Err(refused) = same_origin(&headers) {
        return refused;
    }
    let (room, snapshot, events) = match state.classroom.enter_room(&caller, team_id).await {
        Ok(entered) => entered,
        Err(e) => return from_classroom(&e),
    };
    let classroom = state.classroom.clone();
    bounded(upgrade).on_upgrade(move |socket| async move {
        serve(&classroom, &room, snapshot, events, socket).await;
        if let Err(e) = classroom.leave_room(&room).await {
            eprintln!("dynlab classroom: leaving a room: {e}");
        }
    })
}

/// A browser sends the page's origin with every WebSocket handshake: it must name this
/// server (the `Host` the request was sent to). A client that is not a browser sends
/// none, and needs the session cookie anyway.
fn same_origin(headers: &HeaderMap) -> Result<(), Response> {
    let Some(origin) = headers.get(header::ORIGIN) else {
        return Ok(());
    };
    let host = headers.get(header::HOST).and_then(|h| h.to_str().ok());
    let origin_host = origin
        .to_str()
        .ok()
        .and_then(|o| o.split_once("://"))
        .map(|(_, rest)| rest.trim_end_matches('/'));
    if host.is_some() && origin_host == host {
        Ok(())
    } else {
        Err(crate::error::refusal(
            StatusCode::FORBIDDEN,
            "a room is opened from this server's own pages (the Origin is another site's)",
            Some("Origin"),
        ))
    }
}

/// A token bucket: [`RATE_BURST`] at once, [`RATE_PER_S`] after.
struct Bucket {
    tokens: f64,
    at: Instant,
}

impl Bucket {
    fn take(&mut self) -> bool {
        let now = Instant::now();
        let dt = now.duration_since(self.at).as_secs_f64();
        self.at = now;
        self.tokens = (self.tokens + dt * RATE_PER_S).min(RATE_BURST);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// Both sockets' bounds: message size, buffers (see the constants).
fn bounded(upgrade: WebSocketUpgrade) -> WebSocketUpgrade {
    upgrade
        .max_message_size(MAX_MESSAGE)
        .max_frame_size(MAX_MESSAGE)
        .read_buffer_size(READ_BUFFER)
        .write_buffer_size(0)
        .max_write_buffer_size(MAX_WRITE_BUFFER)
}

fn event_message(event: &dynlab_classroom::RoomEvent) -> Message {
    let mut v = serde_json::to_value(event).unwrap_or_default();
    v["type"] = json!("event");
    text(v)
}

fn text(v: Value) -> Message {
    Message::Text(Utf8Bytes::from(v.to_string()))
}

fn snapshot_message(room: &Room, s: &RoomSnapshot) -> Message {
    let mut v = serde_json::to_value(s).unwrap_or_default();
    v["type"] = json!("snapshot");
    v["you"] = json!({"conn": room.conn(), "who": room.who(), "staff": room.is_staff()});
    text(v)
}

fn error_message(reference: &Value, message: &str, field: Option<&str>) -> Message {
    text(json!({"type": "error", "ref": reference, "error": message, "field": field}))
}

/// The connection's life: the snapshot, then the client's actions and the room's events
/// until either side closes.
async fn serve(
    classroom: &Classroom,
    room: &Room,
    snapshot: RoomSnapshot,
    mut events: RoomEvents,
    mut socket: WebSocket,
) {
    if socket
        .send(snapshot_message(room, &snapshot))
        .await
        .is_err()
    {
        return;
    }
    let mut bucket = Bucket {
        tokens: RATE_BURST,
        at: Instant::now(),
    };
    let mut strikes = 0;
    let mut ping = tokio::time::interval(PING_EVERY);
    ping.tick().await;
    loop {
        let out = tokio::select! {
            incoming = socket.recv() => {
                let Some(Ok(message)) = incoming else { return };
                let text = match message {
                    Message::Text(t) => t,
                    Message::Close(_) => return,
                    Message::Ping(_) | Message::Pong(_) => continue,
                    Message::Binary(_) => {
                        let _ = socket.send(error_message(&Value::Null, "text messages only (JSON)", None)).await;
                        continue;
                    }
                };
                if !bucket.take() {
                    strikes += 1;
                    if strikes > RATE_STRIKES {
                        let _ = socket.send(Message::Close(Some(CloseFrame {
                            code: 1008,
                            reason: Utf8Bytes::from_static("too many messages"),
                        }))).await;
                        return;
                    }
                    let m = format!("too many messages: at most {RATE_PER_S} a second (and {RATE_BURST} at once)");
                    error_message(&Value::Null, &m, None)
                } else {
                    match handle(classroom, room, &mut events, text.as_str()).await {
                        Ok(reply) => reply,
                        Err(close) => {
                            let _ = socket.send(close).await;
                            return;
                        }
                    }
                }
            }
            event = events.recv() => {
                let Some(event) = event else { return };
                if matches!(event.change, Change::Resync) {
                    match classroom.room_snapshot(room).await {
                        Ok(s) => {
                            events.seen(s.version);
                            snapshot_message(room, &s)
                        }
                        Err(_) => return,
                    }
                } else {
                    event_message(&event)
                }
            }
            _ = ping.tick() => Message::Ping(Default::default()),
        };
        if socket.send(out).await.is_err() {
            return;
        }
    }
}

/// One message of the client: the reply to send, or the close frame to end with (the
/// session ended, the student left the team).
async fn handle(
    classroom: &Classroom,
    room: &Room,
    events: &mut RoomEvents,
    text: &str,
) -> Result<Message, Message> {
    let mut value: Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(e) => return Ok(error_message(&Value::Null, &format!("not JSON: {e}"), None)),
    };
    let reference = value
        .as_object_mut()
        .and_then(|o| o.remove("ref"))
        .unwrap_or(Value::Null);
    if value.get("type").and_then(Value::as_str) == Some("snapshot") {
        return match classroom.room_snapshot(room).await {
            Ok(s) => {
                events.seen(s.version);
                Ok(snapshot_message(room, &s))
            }
            Err(e) => Err(closing(&e)),
        };
    }
    let action: Action = match serde_json::from_value(value) {
        Ok(a) => a,
        Err(e) => {
            return Ok(error_message(
                &reference,
                &format!("not a room message: {e}"),
                None,
            ));
        }
    };
    match classroom.act(room, action).await {
        Ok(made) => Ok(text_ack(&reference, made.map(|e| e.version))),
        Err(e @ Error::Unauthenticated(_)) => Err(closing(&e)),
        Err(e) if e.is_internal() => {
            eprintln!("dynlab classroom: room: {e}");
            Ok(error_message(
                &reference,
                "internal error (logged on the server)",
                None,
            ))
        }
        Err(e) => {
            let message = match &e {
                Error::Invalid { message, .. } | Error::Conflict { message, .. } => message.clone(),
                other => other.to_string(),
            };
            Ok(error_message(&reference, &message, e.field()))
        }
    }
}

fn text_ack(reference: &Value, version: Option<i64>) -> Message {
    text(json!({"type": "ack", "ref": reference, "version": version}))
}

/// The close frame for a connection whose caller may no longer be in the room.
fn closing(e: &Error) -> Message {
    let reason = match e {
        Error::Unauthenticated(_) => "signed out, or no longer in this team",
        _ => "the room is not available",
    };
    Message::Close(Some(CloseFrame {
        code: 4401,
        reason: Utf8Bytes::from(reason),
    }))
}

/// `GET /api/assignments/{id}/live`: the staff's live view of every team of an
/// assignment, over a WebSocket. The server sends `{"type": "live", …}` (the whole view,
/// `dynlab_classroom::LiveView`) first and again when events were lost, then `{"type":
/// "event", …}` for every change of every room of the assignment. The client listens,
/// and may ask for the whole view again (`{"type": "refresh"}`, after a submission:
/// a question's state is computed here); the staff act through the REST routes
/// (hands, messages, roles).
pub async fn live(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(assignment_id): Id,
    headers: HeaderMap,
    upgrade: WebSocketUpgrade,
) -> Response {
    if let Err(refused) = same_origin(&headers) {
        return refused;
    }
    let (view, events) = match state.classroom.live_view(&staff, assignment_id).await {
        Ok(v) => v,
        Err(e) => return from_classroom(&e),
    };
    let classroom = state.classroom.clone();
    bounded(upgrade).on_upgrade(move |socket| async move {
        watch(&classroom, &staff, assignment_id, view, events, socket).await;
    })
}

/// The view again, with a new subscription (None: the staff no longer teach it).
async fn fresh_view(
    classroom: &Classroom,
    staff: &Staff,
    assignment_id: i64,
    events: &mut AssignmentEvents,
) -> Option<Message> {
    let (v, fresh) = classroom.live_view(staff, assignment_id).await.ok()?;
    *events = fresh;
    Some(live_message(&v))
}

fn live_message(view: &dynlab_classroom::LiveView) -> Message {
    let mut v = serde_json::to_value(view).unwrap_or_default();
    v["type"] = json!("live");
    text(v)
}

async fn watch(
    classroom: &Classroom,
    staff: &Staff,
    assignment_id: i64,
    view: dynlab_classroom::LiveView,
    mut events: AssignmentEvents,
    mut socket: WebSocket,
) {
    if socket.send(live_message(&view)).await.is_err() {
        return;
    }
    let mut ping = tokio::time::interval(PING_EVERY);
    ping.tick().await;
    loop {
        let out = tokio::select! {
            incoming = socket.recv() => match incoming {
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => return,
                // `{"type": "refresh"}` asks for the whole view again (after a
                // submission, say: a question's state is the server's to compute);
                // anything else is a heartbeat.
                Some(Ok(Message::Text(t))) if t.as_str().contains("\"refresh\"") => {
                    let Some(m) = fresh_view(classroom, staff, assignment_id, &mut events).await else { return };
                    m
                }
                Some(Ok(_)) => continue,
            },
            event = events.recv() => {
                let Some(event) = event else { return };
                if matches!(event.change, Change::Resync) {
                    // Lost events: the whole view again (and the staff still teach it).
                    let Some(m) = fresh_view(classroom, staff, assignment_id, &mut events).await else { return };
                    m
                } else {
                    event_message(&event)
                }
            }
            _ = ping.tick() => Message::Ping(Default::default()),
        };
        if socket.send(out).await.is_err() {
            return;
        }
    }
}
