//! Team rooms and roles against both backends: a member's change reaches the others in
//! version order, a late joiner gets the whole state, another team's room is not found,
//! limits name their field, roles decide who hands in answers, and on PostgreSQL two
//! replicas serve one room.

#[macro_use]
mod common;

use common::{Backend, TestDb, WORKSHEET, fresh};
use dynlab_classroom::{
    Action, AttemptsPolicy, Caller, Change, Class, Classroom, Error, NewAssignment, Options, Roles,
    RoomEvents, Staff, StudentSession, View, now_ms,
};
use std::collections::BTreeMap;
use std::time::Duration;

both!(
    a_change_reaches_the_others_in_order,
    a_late_joiner_gets_the_whole_state,
    another_team_sees_nothing,
    limits_name_their_field,
    members_who_leave_the_team_are_shut_out,
    roles_decide_who_hands_in,
    concurrent_changes_keep_one_order,
    the_live_view_shows_every_team,
);

mod two_replicas_share_a_room {
    #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
    async fn postgres() {
        super::two_replicas_share_a_room(super::Backend::Postgres).await
    }
}

struct World {
    c: Classroom,
    staff: Staff,
    class: Class,
    a: dynlab_classroom::Assignment,
}

fn assignment(roles: Option<Roles>) -> NewAssignment {
    NewAssignment {
        title: Some("Swing".into()),
        worksheet_toml: WORKSHEET.into(),
        opens_at: now_ms() - 3_600_000,
        closes_at: now_ms() + 3_600_000,
        team_size: 4,
        attempts: AttemptsPolicy::Worksheet,
        roles,
    }
}

async fn world_with(db: &TestDb, roles: Option<Roles>) -> World {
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
        .create_assignment(&staff, class.id, &assignment(roles))
        .await
        .unwrap();
    World { c, staff, class, a }
}

async fn student(w: &World, name: &str) -> StudentSession {
    w.c.join("10.0.0.1", &w.class.join_code, name, None)
        .await
        .unwrap()
        .student
}

/// Ada and Ben in team "Pendulums", Cy alone in "Springs".
async fn teams(w: &World) -> (StudentSession, StudentSession, StudentSession, i64, i64) {
    let ada = student(w, "Ada").await;
    let ben = student(w, "Ben").await;
    let cy = student(w, "Cy").await;
    let t = w.c.create_team(&ada, w.a.id, "Pendulums").await.unwrap();
    w.c.join_team(&ben, w.a.id, &t.code).await.unwrap();
    let u = w.c.create_team(&cy, w.a.id, "Springs").await.unwrap();
    (ada, ben, cy, t.id, u.id)
}

fn me(s: &StudentSession) -> Caller {
    Caller::Student(s.clone())
}

/// The next event within 5 s (a missing event fails the test, not hangs it).
async fn next(events: &mut RoomEvents) -> std::sync::Arc<dynlab_classroom::RoomEvent> {
    tokio::time::timeout(Duration::from_secs(5), events.recv())
        .await
        .expect("an event within 5 s")
        .expect("the channel open")
}

/// The first event that `pred` accepts (the ones before it skipped).
async fn until(
    events: &mut RoomEvents,
    pred: impl Fn(&Change) -> bool,
) -> std::sync::Arc<dynlab_classroom::RoomEvent> {
    for _ in 0..50 {
        let e = next(events).await;
        if pred(&e.change) {
            return e;
        }
    }
    panic!("no such event among the next 50");
}

/// No event of this room within 300 ms.
async fn quiet(events: &mut RoomEvents) {
    if let Ok(e) = tokio::time::timeout(Duration::from_millis(300), events.recv()).await {
        panic!("expected no event, got {e:?}");
    }
}

async fn a_change_reaches_the_others_in_order(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, None).await;
    let (ada, ben, _, team, _) = teams(&w).await;
    let (ada_room, _, _) = w.c.enter_room(&me(&ada), team).await.unwrap();
    let (_, ben_first, mut ben_events) = w.c.enter_room(&me(&ben), team).await.unwrap();
    // Ben's own entry is in his snapshot: both are present.
    assert_eq!(ben_first.present.len(), 2);
    let v0 = ben_first.version;

    let acts = [
        Action::Params {
            query: "L=5.2&theta0=20deg".into(),
        },
        Action::Draft {
            question: "T".into(),
            text: "4.57 s".into(),
        },
        Action::Note {
            question: "T".into(),
            text: "small angle: T = 2π√(L/g)\nso about 4.6 s".into(),
        },
        Action::View {
            view: View {
                overlays: vec!["L=4".into()],
                t: 1.5,
                playing: false,
            },
        },
        Action::Focus {
            question: Some("T2".into()),
        },
    ];
    for (i, act) in acts.into_iter().enumerate() {
        let made = w.c.act(&ada_room, act).await.unwrap().expect("an event");
        let got = next(&mut ben_events).await;
        assert_eq!(got.version, v0 + 1 + i as i64, "versions count up by one");
        assert_eq!(*got, *made, "Ben gets what Ada made");
        assert_eq!(got.by.as_ref().unwrap().name, "Ada");
    }
    // The heartbeat changes nothing anyone sees.
    assert!(w.c.act(&ada_room, Action::Ping {}).await.unwrap().is_none());
    quiet(&mut ben_events).await;
    // Leaving is seen.
    w.c.leave_room(&ada_room).await.unwrap();
    let left = next(&mut ben_events).await;
    assert!(matches!(&left.change, Change::Leave { conn } if conn == ada_room.conn()));
}

async fn a_late_joiner_gets_the_whole_state(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, None).await;
    let (ada, ben, _, team, _) = teams(&w).await;
    let (ada_room, _, _) = w.c.enter_room(&me(&ada), team).await.unwrap();
    for act in [
        Action::Params {
            query: "L=5.2".into(),
        },
        Action::Draft {
            question: "T".into(),
            text: "4.5 s".into(),
        },
        Action::Draft {
            question: "T".into(),
            text: "4.57 s".into(),
        },
        Action::Draft {
            question: "why".into(),
            text: "gravity".into(),
        },
        Action::Note {
            question: "T".into(),
            text: "check the units".into(),
        },
        Action::Focus {
            question: Some("why".into()),
        },
        Action::Hand {
            question: Some("T2".into()),
            raised: true,
        },
    ] {
        w.c.act(&ada_room, act).await.unwrap();
    }
    // The staff's hint in the thread.
    let (staff_room, _, _) =
        w.c.enter_room(&Caller::Staff(w.staff.clone()), team)
            .await
            .unwrap();
    w.c.act(
        &staff_room,
        Action::Note {
            question: "T".into(),
            text: "look at the small-angle formula".into(),
        },
    )
    .await
    .unwrap();
    w.c.leave_room(&staff_room).await.unwrap();

    // Ben comes late; reopening the database (a restart) changes nothing.
    let c2 = db.open().await;
    let (_, snap, _) = c2.enter_room(&me(&ben), team).await.unwrap();
    assert_eq!(snap.params, "L=5.2");
    let drafts: BTreeMap<_, _> = snap
        .drafts
        .iter()
        .map(|d| (d.question.as_str(), d.text.as_str()))
        .collect();
    assert_eq!(
        drafts,
        BTreeMap::from([("T", "4.57 s"), ("why", "gravity")])
    );
    let notes: Vec<_> = snap
        .notes
        .iter()
        .map(|n| (n.by.kind.as_str(), n.text.as_str()))
        .collect();
    assert_eq!(
        notes,
        [
            ("student", "check the units"),
            ("staff", "look at the small-angle formula")
        ]
    );
    let present: Vec<_> = snap
        .present
        .iter()
        .map(|p| (p.who.name.as_str(), p.question.as_deref()))
        .collect();
    assert_eq!(present, [("Ada", Some("why")), ("Ben", None)]);
    assert_eq!(snap.hands.len(), 1);
    assert_eq!(snap.hands[0].question.as_deref(), Some("T2"));
    let ada_did = snap
        .participation
        .iter()
        .find(|p| p.student_id == ada.student_id())
        .unwrap();
    assert_eq!((ada_did.runs, ada_did.drafts, ada_did.notes), (1, 3, 1));
    // Every change counted: 7 of Ada's + her entry, the staff's entry, note and
    // leaving, Ben's entry.
    assert_eq!(snap.version, 12);
}

async fn another_team_sees_nothing(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, None).await;
    let (ada, _, cy, team, cy_team) = teams(&w).await;
    // Cy cannot enter Ada's room: the same answer as a team that does not exist.
    assert!(matches!(
        w.c.enter_room(&me(&cy), team).await,
        Err(Error::NotFound { what: "team" })
    ));
    assert!(matches!(
        w.c.enter_room(&me(&cy), 987_654).await,
        Err(Error::NotFound { what: "team" })
    ));
    // Cy in his own room hears nothing of Ada's.
    let (_, _, mut cy_events) = w.c.enter_room(&me(&cy), cy_team).await.unwrap();
    let (ada_room, _, _) = w.c.enter_room(&me(&ada), team).await.unwrap();
    w.c.act(
        &ada_room,
        Action::Draft {
            question: "T".into(),
            text: "4.57 s".into(),
        },
    )
    .await
    .unwrap();
    quiet(&mut cy_events).await;
    // Staff of another class cannot enter either.
    let other =
        w.c.create_staff(&w.staff, "ta2", "T. A.", "another long password", false)
            .await
            .unwrap();
    let other =
        w.c.login("10.0.0.2", &other.username, "another long password")
            .await
            .unwrap()
            .0;
    assert!(matches!(
        w.c.enter_room(&Caller::Staff(other), team).await,
        Err(Error::NotFound { what: "team" })
    ));
}

async fn limits_name_their_field(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, None).await;
    let (ada, _, _, team, _) = teams(&w).await;
    let (room, _, _) = w.c.enter_room(&me(&ada), team).await.unwrap();
    let refused = |r: Result<_, Error>| match r {
        Err(Error::Invalid { field, message }) => format!("{field}: {message}"),
        other => panic!("expected a refusal, got {other:?}"),
    };
    let long = "x".repeat(dynlab_worksheet::MAX_ANSWER_BYTES + 1);
    let m = refused(
        w.c.act(
            &room,
            Action::Draft {
                question: "T".into(),
                text: long,
            },
        )
        .await,
    );
    assert_eq!(m, "text: at most 200 bytes, got 201");
    let m = refused(
        w.c.act(
            &room,
            Action::Note {
                question: "nope".into(),
                text: "hi".into(),
            },
        )
        .await,
    );
    assert_eq!(m, "question: no question 'nope' in this worksheet");
    let m = refused(
        w.c.act(
            &room,
            Action::Note {
                question: "T".into(),
                text: "   ".into(),
            },
        )
        .await,
    );
    assert_eq!(m, "text: must not be empty");
    let m = refused(
        w.c.act(
            &room,
            Action::Params {
                query: "L=".to_string() + &"9".repeat(2000),
            },
        )
        .await,
    );
    assert_eq!(m, "query: at most 2000 bytes, got 2002");
    let m = refused(
        w.c.act(
            &room,
            Action::View {
                view: View {
                    overlays: vec!["a".into(); 5],
                    t: 0.0,
                    playing: true,
                },
            },
        )
        .await,
    );
    assert_eq!(m, "view.overlays: at most 4, got 5");
    // The staff watch: they may not change the team's parameters or drafts.
    let (staff_room, _, _) =
        w.c.enter_room(&Caller::Staff(w.staff.clone()), team)
            .await
            .unwrap();
    assert!(matches!(
        w.c.act(
            &staff_room,
            Action::Params {
                query: "L=4".into()
            }
        )
        .await,
        Err(Error::Forbidden(_))
    ));
    // Once the assignment closes, the room keeps what it holds and takes nothing new.
    w.c.set_assignment_times(&w.staff, w.a.id, now_ms() - 7_200_000, now_ms() - 1000)
        .await
        .unwrap();
    for act in [
        Action::Draft {
            question: "T".into(),
            text: "1 s".into(),
        },
        Action::Note {
            question: "T".into(),
            text: "late".into(),
        },
        Action::Hand {
            question: None,
            raised: true,
        },
    ] {
        assert!(matches!(w.c.act(&room, act).await, Err(Error::Closed(_))));
    }
    assert!(
        w.c.act(
            &room,
            Action::Params {
                query: "L=4".into()
            }
        )
        .await
        .is_ok()
    );
    // An unknown message type is refused by its reader (the web layer's JSON).
    assert!(serde_json::from_str::<Action>(r#"{"type":"delete_team"}"#).is_err());
    assert!(serde_json::from_str::<Action>(r#"{"type":"ping","extra":1}"#).is_err());
}

async fn members_who_leave_the_team_are_shut_out(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, None).await;
    let (ada, ben, _, team, cy_team) = teams(&w).await;
    let (ada_room, _, _) = w.c.enter_room(&me(&ada), team).await.unwrap();
    let (ben_room, _, _) = w.c.enter_room(&me(&ben), team).await.unwrap();
    // The staff move Ben to the other team: his open connection may no longer act.
    w.c.move_student(&w.staff, w.a.id, ben.student_id(), Some(cy_team))
        .await
        .unwrap();
    assert!(matches!(
        w.c.act(&ben_room, Action::Ping {}).await,
        Err(Error::Unauthenticated(_))
    ));
    assert!(matches!(
        w.c.room_snapshot(&ben_room).await,
        Err(Error::Unauthenticated(_))
    ));
    // Ada signs out: her connection is shut out too.
    w.c.logout(&me(&ada)).await.unwrap();
    assert!(matches!(
        w.c.act(&ada_room, Action::Ping {}).await,
        Err(Error::Unauthenticated(_))
    ));
}

async fn roles_decide_who_hands_in(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, Some(Roles::pogil())).await;
    let (ada, ben, _, team, _) = teams(&w).await;
    let (_, snap, mut events) = w.c.enter_room(&me(&ada), team).await.unwrap();
    // Two members, sorted by id: Ada manager + skeptic, Ben recorder + spokesperson.
    let roles: Vec<_> = snap
        .roles
        .members
        .iter()
        .map(|m| (m.name.as_str(), m.roles.join("+")))
        .collect();
    assert_eq!(
        roles,
        [
            ("Ada", "manager+skeptic".to_string()),
            ("Ben", "recorder+spokesperson".to_string())
        ]
    );
    assert_eq!(snap.roles.source, "rotation");
    let refused = w.c.submit(&ada, w.a.id, "T", "4.5 s").await.unwrap_err();
    assert_eq!(
        refused.to_string(),
        "role: only the recorder (Ben) hands in the team's answers: share yours as a draft"
    );
    let done = w.c.submit(&ben, w.a.id, "T", "4.5 s").await.unwrap();
    // The room hears of it, without the verdict's details.
    let e = next(&mut events).await;
    match &e.change {
        Change::Submitted { question, status } => {
            assert_eq!(question, "T");
            assert_eq!(
                status,
                &serde_json::to_value(done.verdict.status)
                    .unwrap()
                    .as_str()
                    .unwrap()
                    .to_string()
            );
        }
        other => panic!("expected Submitted, got {other:?}"),
    }

    // The instructor makes Ada the recorder: now only she hands in.
    let given = BTreeMap::from([
        (ada.student_id(), vec!["recorder".to_string()]),
        (ben.student_id(), vec!["manager".into(), "skeptic".into()]),
    ]);
    let r = w.c.set_roles(&w.staff, team, &given).await.unwrap();
    assert_eq!(r.source, "staff");
    let e = next(&mut events).await;
    assert!(matches!(&e.change, Change::Roles { roles } if roles == &r));
    w.c.submit(&ada, w.a.id, "T2", "9 s").await.unwrap();
    assert!(w.c.submit(&ben, w.a.id, "T2", "9 s").await.is_err());
    // Without a recorder, the roles are refused.
    let no_recorder = BTreeMap::from([
        (ada.student_id(), vec!["manager".to_string()]),
        (ben.student_id(), vec!["skeptic".to_string()]),
    ]);
    assert_eq!(
        w.c.set_roles(&w.staff, team, &no_recorder)
            .await
            .unwrap_err()
            .to_string(),
        "roles: someone must be the recorder: only the recorder hands in answers"
    );
    // A member who joins ends the staff's roles: the rotation decides again.
    let dee = student(&w, "Dee").await;
    let t = w.c.my_team(&ada, w.a.id).await.unwrap().unwrap();
    w.c.join_team(&dee, w.a.id, &t.code).await.unwrap();
    let (_, snap, _) = w.c.enter_room(&me(&dee), team).await.unwrap();
    assert_eq!(snap.roles.source, "rotation");
    assert_eq!(snap.roles.members.len(), 3);

    // The next assignment with roles: the same team rotates by one.
    let next_a =
        w.c.create_assignment(&w.staff, w.class.id, &assignment(Some(Roles::pogil())))
            .await
            .unwrap();
    w.c.copy_teams(&w.staff, w.a.id, next_a.id).await.unwrap();
    let t2 = w.c.my_team(&ada, next_a.id).await.unwrap().unwrap();
    let (_, snap2, _) = w.c.enter_room(&me(&ada), t2.id).await.unwrap();
    let of = |s: &dynlab_classroom::RoomSnapshot| -> Vec<String> {
        s.roles.members.iter().map(|m| m.roles.join("+")).collect()
    };
    // Three members (Ada, Ben, Dee by id): k = 0 then k = 1.
    assert_eq!(of(&snap), ["manager+spokesperson", "recorder", "skeptic"]);
    assert_eq!(of(&snap2), ["skeptic", "manager+spokesperson", "recorder"]);
}

async fn concurrent_changes_keep_one_order(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, None).await;
    let (ada, ben, _, team, _) = teams(&w).await;
    let (ada_room, _, _) = w.c.enter_room(&me(&ada), team).await.unwrap();
    let (ben_room, _, _) = w.c.enter_room(&me(&ben), team).await.unwrap();
    let (_, snap, mut watcher) =
        w.c.enter_room(&Caller::Staff(w.staff.clone()), team)
            .await
            .unwrap();
    const EACH: usize = 40;
    let mut tasks = Vec::new();
    for (room, q) in [(ada_room, "T"), (ben_room, "T2")] {
        let c = w.c.clone();
        tasks.push(tokio::spawn(async move {
            for i in 0..EACH {
                c.act(
                    &room,
                    Action::Draft {
                        question: q.into(),
                        text: format!("{i} s"),
                    },
                )
                .await
                .unwrap();
            }
        }));
    }
    let mut last = snap.version;
    let mut texts = BTreeMap::new();
    for _ in 0..2 * EACH {
        let e = next(&mut watcher).await;
        assert_eq!(e.version, last + 1, "no gap, no reordering");
        last = e.version;
        if let Change::Draft { draft } = &e.change {
            texts.insert(draft.question.clone(), draft.text.clone());
        }
    }
    for t in tasks {
        t.await.unwrap();
    }
    // The last event of each question is the stored draft.
    let (_, after, _) = w.c.enter_room(&me(&ada), team).await.unwrap();
    for d in &after.drafts {
        assert_eq!(texts[&d.question], d.text);
        assert_eq!(d.text, format!("{} s", EACH - 1));
    }
}

async fn two_replicas_share_a_room(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, None).await;
    let replica = db.open().await;
    let (ada, ben, _, team, _) = teams(&w).await;
    let (ada_room, _, mut ada_events) = w.c.enter_room(&me(&ada), team).await.unwrap();
    let (ben_room, _, mut ben_events) = replica.enter_room(&me(&ben), team).await.unwrap();
    // Ada (replica 1) hears Ben's entry on replica 2.
    let e = next(&mut ada_events).await;
    assert!(matches!(&e.change, Change::Enter { presence } if presence.who.name == "Ben"));
    let made =
        w.c.act(
            &ada_room,
            Action::Draft {
                question: "T".into(),
                text: "4.57 s".into(),
            },
        )
        .await
        .unwrap()
        .unwrap();
    assert_eq!(*next(&mut ben_events).await, *made);
    let made = replica
        .act(
            &ben_room,
            Action::Params {
                query: "L=4.4".into(),
            },
        )
        .await
        .unwrap()
        .unwrap();
    // Both replicas' subscribers get it, Ada's own included.
    let e = next(&mut ada_events).await;
    assert!(matches!(&e.change, Change::Draft { .. }), "her own first");
    assert_eq!(*next(&mut ada_events).await, *made);
    // A submission on replica 2 reaches replica 1.
    replica.submit(&ben, w.a.id, "T", "4.2 s").await.unwrap();
    let e = next(&mut ada_events).await;
    assert!(matches!(&e.change, Change::Submitted { question, .. } if question == "T"));
}

/// The right answer to `q` for a team's seed, as text with its unit (the library's key).
fn right_answer(seed: i64, q: &str) -> String {
    let ws = dynlab_worksheet::Worksheet::load(WORKSHEET).unwrap();
    match &ws.key(seed as u64).unwrap().answer(q).unwrap().answer {
        dynlab_worksheet::KeyAnswer::Numeric { text, .. } => text.clone(),
        other => panic!("not numeric: {other:?}"),
    }
}

async fn the_live_view_shows_every_team(b: Backend) {
    let db = fresh(b);
    let w = world_with(&db, None).await;
    let (ada, ben, cy, team, cy_team) = teams(&w).await;
    let (ada_room, _, mut ada_events) = w.c.enter_room(&me(&ada), team).await.unwrap();
    let (cy_room, _, mut cy_events) = w.c.enter_room(&me(&cy), cy_team).await.unwrap();
    w.c.act(
        &ada_room,
        Action::Draft {
            question: "T2".into(),
            text: "9 s".into(),
        },
    )
    .await
    .unwrap();
    // Ben: two wrong answers to T (stuck); Cy: T right at once.
    w.c.submit(&ben, w.a.id, "T", "1 s").await.unwrap();
    w.c.submit(&ben, w.a.id, "T", "2 s").await.unwrap();
    let cy_seed = w.c.my_team(&cy, w.a.id).await.unwrap().unwrap().seed;
    let right = right_answer(cy_seed, "T");
    assert!(
        w.c.submit(&cy, w.a.id, "T", &right)
            .await
            .unwrap()
            .verdict
            .counted
    );
    w.c.act(
        &cy_room,
        Action::Hand {
            question: Some("T2".into()),
            raised: true,
        },
    )
    .await
    .unwrap();

    let (view, mut events) = w.c.live_view(&w.staff, w.a.id).await.unwrap();
    assert_eq!(view.questions, ["T", "T2", "why"]);
    let by_name = |n: &str| view.teams.iter().find(|t| t.name == n).unwrap().clone();
    let ours = by_name("Pendulums");
    let theirs = by_name("Springs");
    let state = |t: &dynlab_classroom::LiveTeam, q: &str| t.questions[q].state;
    use dynlab_classroom::State;
    assert_eq!(state(&ours, "T"), State::Stuck);
    assert_eq!(ours.questions["T"].wrong, 2);
    assert_eq!(state(&ours, "T2"), State::Working);
    assert_eq!(state(&ours, "why"), State::NotStarted);
    assert_eq!(state(&theirs, "T"), State::Correct);
    assert_eq!(theirs.hands.len(), 1);
    assert!(ours.hands.is_empty());
    assert_eq!(ours.present.len(), 1);
    let work: Vec<_> = ours
        .work
        .iter()
        .map(|m| (m.name.as_str(), m.drafts, m.submissions))
        .collect();
    assert_eq!(work, [("Ada", 1, 0), ("Ben", 0, 2)]);

    // The instructor answers Cy's hand: Cy's room hears it, the live view too.
    let lowered = w.c.lower_hand(&w.staff, cy_team).await.unwrap().unwrap();
    assert!(lowered.lowered_at.is_some());
    until(
        &mut cy_events,
        |c| matches!(c, Change::Hand { hand } if hand.lowered_at.is_some()),
    )
    .await;
    let e = events.recv().await.unwrap();
    assert_eq!(e.team_id, cy_team);
    assert!(matches!(&e.change, Change::Hand { .. }));
    // A message to everyone reaches both rooms; one to Cy's team only his.
    w.c.send_message(&w.staff, w.a.id, None, "Ten minutes left")
        .await
        .unwrap();
    for ev in [&mut ada_events, &mut cy_events] {
        until(
            ev,
            |c| matches!(c, Change::Message { message } if message.text == "Ten minutes left"),
        )
        .await;
    }
    w.c.send_message(&w.staff, w.a.id, Some(cy_team), "Check your units in T2")
        .await
        .unwrap();
    let e = next(&mut cy_events).await;
    assert!(matches!(&e.change, Change::Message { message } if message.team_id == Some(cy_team)));
    quiet(&mut ada_events).await;
    // What each room keeps: Ada's room has the message to everyone, not Cy's hint.
    let (_, snap, _) = w.c.enter_room(&me(&ben), team).await.unwrap();
    let texts: Vec<_> = snap.messages.iter().map(|m| m.text.as_str()).collect();
    assert_eq!(texts, ["Ten minutes left"]);
    // Staff of no class of theirs: not found; a team of another assignment: not found.
    assert!(matches!(
        w.c.send_message(&w.staff, w.a.id, Some(987_654), "x").await,
        Err(Error::NotFound { .. })
    ));
    assert!(matches!(
        w.c.send_message(&w.staff, w.a.id, None, "   ").await,
        Err(Error::Invalid { .. })
    ));
}
