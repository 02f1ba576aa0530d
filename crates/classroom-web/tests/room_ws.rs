//! The team room's WebSocket through a real server on loopback, on SQLite and on
//! PostgreSQL: the snapshot first, a member's change reaching the others with its
//! version and the sender's ack, another team's id and another site's page refused at
//! the handshake, limits on size and rate, a member moved out shut out, a submission
//! heard by the room, and on PostgreSQL two servers (replicas) sharing one room.

#[path = "../../classroom/tests/common/mod.rs"]
#[macro_use]
mod common;

use common::{Backend, TestDb, WORKSHEET, fresh};
use dynlab_classroom::{
    AttemptsPolicy, Class, Classroom, NewAssignment, Options, Staff, StudentSession, now_ms,
};
use dynlab_classroom_web::{ClassState, app};
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use std::time::Duration;
use tokio_tungstenite::tungstenite::{self, Message, client::IntoClientRequest};

type Socket =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

both!(
    members_share_changes_with_versions_and_acks,
    the_handshake_refuses_strangers,
    size_and_rate_are_bounded,
    a_member_moved_out_is_closed,
    a_submission_is_heard_and_a_reconnect_gets_it_all,
    the_live_view_is_the_staffs,
);

mod two_servers_share_a_room {
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn postgres() {
        super::two_servers_share_a_room(super::Backend::Postgres).await
    }
}

struct World {
    _db: TestDb,
    c: Classroom,
    staff: Staff,
    class: Class,
    a: dynlab_classroom::Assignment,
    base: String,
}

/// A server (the whole app on a loopback port) over a fresh database with a class and
/// an open assignment.
async fn world(b: Backend) -> World {
    let db = fresh(b);
    let c = db
        .open_with(Options {
            rate_max: 10_000,
            ..Options::default()
        })
        .await;
    let token = c.setup_token().unwrap().to_string();
    let (staff, _) = c
        .redeem_setup(&token, "prof", "Prof. Gray", "a long password")
        .await
        .unwrap();
    let class = c.create_class(&staff, "Dynamics").await.unwrap();
    let a = c
        .create_assignment(
            &staff,
            class.id,
            &NewAssignment {
                title: Some("Swing".into()),
                worksheet_toml: WORKSHEET.into(),
                opens_at: now_ms() - 3_600_000,
                closes_at: now_ms() + 3_600_000,
                team_size: 4,
                attempts: AttemptsPolicy::Worksheet,
                roles: None,
            },
        )
        .await
        .unwrap();
    let base = serve(&c).await;
    World {
        _db: db,
        c,
        staff,
        class,
        a,
        base,
    }
}

async fn serve(c: &Classroom) -> String {
    let state = ClassState::new(c.clone(), false).unwrap();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    tokio::spawn(dynlab_web::server::serve(
        listener,
        app(state, dynlab_web::Limits::default()),
    ));
    format!("127.0.0.1:{}", addr.port())
}

/// A student joined, with their session token.
async fn join(w: &World, name: &str) -> (StudentSession, String) {
    let j =
        w.c.join("10.0.0.1", &w.class.join_code, name, None)
            .await
            .unwrap();
    (j.student, j.session.token)
}

/// Opens team `team`'s room with this session cookie (and an Origin, if given).
async fn open(
    base: &str,
    team: i64,
    token: &str,
    origin: Option<&str>,
) -> Result<Socket, tungstenite::Error> {
    open_path(base, &format!("/api/teams/{team}/room"), token, origin).await
}

async fn open_path(
    base: &str,
    path: &str,
    token: &str,
    origin: Option<&str>,
) -> Result<Socket, tungstenite::Error> {
    let mut req = format!("ws://{base}{path}").into_client_request().unwrap();
    req.headers_mut()
        .insert("cookie", format!("dynlab_session={token}").parse().unwrap());
    if let Some(o) = origin {
        req.headers_mut().insert("origin", o.parse().unwrap());
    }
    tokio_tungstenite::connect_async(req).await.map(|(s, _)| s)
}

/// The next JSON message within 5 s (pings skipped).
async fn recv(s: &mut Socket) -> Value {
    loop {
        let m = tokio::time::timeout(Duration::from_secs(5), s.next())
            .await
            .expect("a message within 5 s")
            .expect("the socket open")
            .expect("a frame");
        match m {
            Message::Text(t) => return serde_json::from_str(t.as_str()).unwrap(),
            Message::Ping(_) | Message::Pong(_) => {}
            other => panic!("expected text, got {other:?}"),
        }
    }
}

/// The next message of `kind` (events of others' entries skipped).
async fn recv_kind(s: &mut Socket, kind: &str) -> Value {
    loop {
        let v = recv(s).await;
        if v["type"] == "event" && v["kind"] == kind || v["type"] == kind {
            return v;
        }
    }
}

async fn send(s: &mut Socket, v: Value) {
    s.send(Message::Text(v.to_string().into())).await.unwrap();
}

fn status_of(r: Result<Socket, tungstenite::Error>) -> u16 {
    match r {
        Err(tungstenite::Error::Http(resp)) => resp.status().as_u16(),
        Err(e) => panic!("expected an HTTP refusal, got {e}"),
        Ok(_) => panic!("expected a refusal, the room opened"),
    }
}

/// Ada and Ben in one team, Cy in another: (tokens, team ids).
async fn teams(w: &World) -> ([(StudentSession, String); 3], i64, i64) {
    let ada = join(w, "Ada").await;
    let ben = join(w, "Ben").await;
    let cy = join(w, "Cy").await;
    let t = w.c.create_team(&ada.0, w.a.id, "Pendulums").await.unwrap();
    w.c.join_team(&ben.0, w.a.id, &t.code).await.unwrap();
    let u = w.c.create_team(&cy.0, w.a.id, "Springs").await.unwrap();
    ([ada, ben, cy], t.id, u.id)
}

async fn members_share_changes_with_versions_and_acks(b: Backend) {
    let w = world(b).await;
    let ([ada, ben, _], team, _) = teams(&w).await;
    let origin = format!("http://{}", w.base);
    let mut a = open(&w.base, team, &ada.1, Some(&origin)).await.unwrap();
    let first = recv(&mut a).await;
    assert_eq!(first["type"], "snapshot");
    assert_eq!(first["you"]["who"]["name"], "Ada");
    let mut bs = open(&w.base, team, &ben.1, None).await.unwrap();
    let snap = recv(&mut bs).await;
    assert_eq!(snap["present"].as_array().unwrap().len(), 2);
    let v0 = snap["version"].as_i64().unwrap();
    // Ada hears Ben come in.
    let entered = recv_kind(&mut a, "enter").await;
    assert_eq!(entered["presence"]["who"]["name"], "Ben");

    send(
        &mut a,
        json!({"type": "draft", "question": "T", "text": "4.57 s", "ref": 7}),
    )
    .await;
    let ack = recv_kind(&mut a, "ack").await;
    assert_eq!(
        (ack["ref"].clone(), ack["version"].as_i64()),
        (json!(7), Some(v0 + 1))
    );
    let e = recv_kind(&mut bs, "draft").await;
    assert_eq!(e["version"], v0 + 1);
    assert_eq!(e["draft"]["text"], "4.57 s");
    assert_eq!(e["by"]["name"], "Ada");

    send(&mut bs, json!({"type": "params", "query": "L=5.5"})).await;
    let e = recv_kind(&mut a, "params").await;
    assert_eq!(
        (e["query"].as_str(), e["version"].as_i64()),
        (Some("L=5.5"), Some(v0 + 2))
    );

    // A refusal names the field and the message's ref.
    send(
        &mut a,
        json!({"type": "note", "question": "nope", "text": "x", "ref": 8}),
    )
    .await;
    let err = recv_kind(&mut a, "error").await;
    assert_eq!(err["ref"], 8);
    assert_eq!(err["field"], "question");
    assert_eq!(err["error"], "no question 'nope' in this worksheet");
    // Not an action: said so.
    send(&mut a, json!({"type": "delete_team"})).await;
    let err = recv_kind(&mut a, "error").await;
    assert!(
        err["error"]
            .as_str()
            .unwrap()
            .starts_with("not a room message"),
        "{err}"
    );
    // Asked for, a snapshot comes (with the changes so far).
    send(&mut bs, json!({"type": "snapshot"})).await;
    let s = recv_kind(&mut bs, "snapshot").await;
    assert_eq!(s["params"], "L=5.5");
    assert_eq!(s["drafts"][0]["text"], "4.57 s");
    // Closing is leaving.
    bs.close(None).await.unwrap();
    let left = recv_kind(&mut a, "leave").await;
    assert_eq!(left["conn"], snap["you"]["conn"]);
}

async fn the_handshake_refuses_strangers(b: Backend) {
    let w = world(b).await;
    let ([ada, _, cy], team, _) = teams(&w).await;
    // Another team's member: 404, as for a team that does not exist.
    assert_eq!(status_of(open(&w.base, team, &cy.1, None).await), 404);
    assert_eq!(status_of(open(&w.base, 99_999, &ada.1, None).await), 404);
    assert_eq!(
        status_of(open(&w.base, team, "no-such-session", None).await),
        401
    );
    // A page of another site opening the room with Ada's cookie.
    assert_eq!(
        status_of(open(&w.base, team, &ada.1, Some("http://evil.example")).await),
        403
    );
    // Staff of the class may watch.
    let (_, session) =
        w.c.login("10.0.0.3", "prof", "a long password")
            .await
            .unwrap();
    let mut s = open(&w.base, team, &session.token, None).await.unwrap();
    let snap = recv(&mut s).await;
    assert_eq!(snap["you"]["staff"], true);
    // …but not change what the team looks at.
    send(&mut s, json!({"type": "params", "query": "L=4", "ref": 1})).await;
    let err = recv_kind(&mut s, "error").await;
    assert!(
        err["error"].as_str().unwrap().contains("staff watch"),
        "{err}"
    );
}

async fn size_and_rate_are_bounded(b: Backend) {
    let w = world(b).await;
    let ([ada, _, _], team, _) = teams(&w).await;
    let mut a = open(&w.base, team, &ada.1, None).await.unwrap();
    recv(&mut a).await;
    // A burst past the limit: the excess is refused, naming the limit.
    for _ in 0..60 {
        send(&mut a, json!({"type": "ping"})).await;
    }
    let mut acks = 0;
    let mut refused = 0;
    for _ in 0..60 {
        let v = recv(&mut a).await;
        match v["type"].as_str() {
            Some("ack") => acks += 1,
            Some("error") => {
                assert!(
                    v["error"]
                        .as_str()
                        .unwrap()
                        .starts_with("too many messages")
                );
                refused += 1;
            }
            _ => {}
        }
    }
    assert!((30..=36).contains(&acks), "{acks} of 60 accepted");
    assert_eq!(acks + refused, 60);
    // A message over the size limit closes the connection.
    let big = json!({"type": "note", "question": "T", "text": "x".repeat(9000)});
    let _ = a.send(Message::Text(big.to_string().into())).await;
    let closed = tokio::time::timeout(Duration::from_secs(5), async {
        loop {
            match a.next().await {
                None | Some(Err(_)) | Some(Ok(Message::Close(_))) => return true,
                Some(Ok(_)) => {}
            }
        }
    })
    .await
    .expect("closed within 5 s");
    assert!(closed);
}

async fn a_member_moved_out_is_closed(b: Backend) {
    let w = world(b).await;
    let ([_, ben, _], team, other) = teams(&w).await;
    let mut bs = open(&w.base, team, &ben.1, None).await.unwrap();
    recv(&mut bs).await;
    w.c.move_student(&w.staff, w.a.id, ben.0.student_id(), Some(other))
        .await
        .unwrap();
    send(
        &mut bs,
        json!({"type": "draft", "question": "T", "text": "1 s"}),
    )
    .await;
    let code = tokio::time::timeout(Duration::from_secs(5), async {
        loop {
            match bs.next().await {
                Some(Ok(Message::Close(Some(f)))) => return u16::from(f.code),
                Some(Ok(_)) => {}
                other => panic!("expected a close frame, got {other:?}"),
            }
        }
    })
    .await
    .unwrap();
    assert_eq!(code, 4401);
    // And the room no longer opens for him.
    assert_eq!(status_of(open(&w.base, team, &ben.1, None).await), 404);
}

async fn a_submission_is_heard_and_a_reconnect_gets_it_all(b: Backend) {
    let w = world(b).await;
    let ([ada, ben, _], team, _) = teams(&w).await;
    let mut a = open(&w.base, team, &ada.1, None).await.unwrap();
    recv(&mut a).await;
    w.c.submit(&ben.0, w.a.id, "T", "4.5 s").await.unwrap();
    let e = recv_kind(&mut a, "submitted").await;
    assert_eq!(e["question"], "T");
    assert_eq!(e["by"]["name"], "Ben");
    // The event says which status, never the key.
    assert!(
        e.get("verdict").is_none() && !e.to_string().contains("key"),
        "{e}"
    );
    // Ada drops; Ben types meanwhile; Ada comes back to all of it.
    drop(a);
    let mut bs = open(&w.base, team, &ben.1, None).await.unwrap();
    recv(&mut bs).await;
    send(
        &mut bs,
        json!({"type": "draft", "question": "T2", "text": "9.1 s"}),
    )
    .await;
    recv_kind(&mut bs, "ack").await;
    let mut a = open(&w.base, team, &ada.1, None).await.unwrap();
    let snap = recv(&mut a).await;
    assert_eq!(snap["drafts"][0]["question"], "T2");
    assert_eq!(snap["drafts"][0]["text"], "9.1 s");
    assert_eq!(snap["drafts"][0]["by"]["name"], "Ben");
}

async fn two_servers_share_a_room(b: Backend) {
    let w = world(b).await;
    let replica = w._db.open().await;
    let second = serve(&replica).await;
    let ([ada, ben, _], team, _) = teams(&w).await;
    let mut a = open(&w.base, team, &ada.1, None).await.unwrap();
    recv(&mut a).await;
    let mut bs = open(&second, team, &ben.1, None).await.unwrap();
    recv(&mut bs).await;
    recv_kind(&mut a, "enter").await;
    send(
        &mut bs,
        json!({"type": "draft", "question": "T", "text": "4.6 s"}),
    )
    .await;
    let e = recv_kind(&mut a, "draft").await;
    assert_eq!(e["draft"]["text"], "4.6 s");
    send(&mut a, json!({"type": "params", "query": "L=4.1"})).await;
    let e = recv_kind(&mut bs, "params").await;
    assert_eq!(e["query"], "L=4.1");
}

async fn the_live_view_is_the_staffs(b: Backend) {
    let w = world(b).await;
    let ([ada, ben, _], team, _) = teams(&w).await;
    let path = format!("/api/assignments/{}/live", w.a.id);
    // A student: refused (403); another site's page: refused; no session: 401.
    assert_eq!(
        status_of(open_path(&w.base, &path, &ada.1, None).await),
        403
    );
    assert_eq!(
        status_of(open_path(&w.base, &path, "nope", None).await),
        401
    );
    let (_, session) =
        w.c.login("10.0.0.3", "prof", "a long password")
            .await
            .unwrap();
    assert_eq!(
        status_of(open_path(&w.base, &path, &session.token, Some("http://evil.example")).await),
        403
    );
    // Staff of another class: the assignment is not found.
    w.c.create_staff(&w.staff, "ta2", "T. A.", "another long password", false)
        .await
        .unwrap();
    let (_, other) =
        w.c.login("10.0.0.4", "ta2", "another long password")
            .await
            .unwrap();
    assert_eq!(
        status_of(open_path(&w.base, &path, &other.token, None).await),
        404
    );

    let mut live = open_path(&w.base, &path, &session.token, None)
        .await
        .unwrap();
    let view = recv(&mut live).await;
    assert_eq!(view["type"], "live");
    assert_eq!(view["teams"].as_array().unwrap().len(), 2);
    // A member's change in any room arrives; a refresh asked for comes whole.
    let mut a = open(&w.base, team, &ada.1, None).await.unwrap();
    recv(&mut a).await;
    send(
        &mut a,
        json!({"type": "draft", "question": "T", "text": "4.5 s"}),
    )
    .await;
    let e = recv_kind(&mut live, "draft").await;
    assert_eq!(e["team_id"], team);
    w.c.submit(&ben.0, w.a.id, "T", "1 s").await.unwrap();
    recv_kind(&mut live, "submitted").await;
    send(&mut live, json!({"type": "refresh"})).await;
    let view = recv_kind(&mut live, "live").await;
    let ours = view["teams"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["team_id"] == team)
        .unwrap();
    assert_eq!(ours["questions"]["T"]["state"], "working");
    assert_eq!(ours["questions"]["T"]["wrong"], 1);
}
