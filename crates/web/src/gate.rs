//! The compute gate: which requests get a place, and which a worker.
//!
//! Every request that computes (a run, a fit, a model, a worksheet's key) goes through
//! [`crate::api::compute`]: it takes a *place* (at most `Limits::max_in_flight` at once;
//! beyond, 503), then waits for a *worker* (one per core). Alone, that let one client take
//! every place: 400 connections of expensive model runs from one script held all 256, and
//! every other client's cheap run was refused as busy (issue 18). So:
//!
//! - one client holds at most `Limits::per_client` places at once ([`PER_CLIENT`]);
//!   beyond, its request is refused at once with 429 and `Retry-After`, and the other
//!   places stay for the others;
//! - one address holds at most `Limits::per_address` places (half of them by default),
//!   whatever cookies it sends: this crate has no sessions and does not check the cookie,
//!   so a script could make up a new one for every request;
//! - a free worker goes to the waiting request whose client has the fewest requests
//!   computing, among those to the client served longest ago (or never), and only then
//!   to the earliest: a client with seven requests waiting does not make another
//!   client's one wait behind all seven, only for the next worker to come free.
//!
//! A client is its session cookie (`dynlab_session`, the classroom's), hashed with a key
//! drawn when the limits are made, so the value is neither kept nor logged; without one,
//! its address: the connection's peer, or with `Limits::trust_proxy` (`dynlab serve
//! --behind-proxy`) the last address of `X-Forwarded-For`, the one the proxy added, as
//! the classroom's rate limits do. An IPv6 address counts by its /64 network, which is
//! usually one machine's. A request without a peer (a test without a socket) is one
//! client, "unknown".

use axum::extract::{ConnectInfo, FromRequestParts};
use axum::http::HeaderMap;
use axum::http::request::Parts;
use std::collections::HashMap;
use std::hash::BuildHasher;
use std::net::{IpAddr, SocketAddr};
use std::sync::{Arc, Mutex, MutexGuard};
use tokio::sync::{OwnedSemaphorePermit, Semaphore, oneshot};

/// The places one client may hold at once, by default. The pages send one run at a time
/// (with at most a download or a fit beside it), so 8 leaves room for a student with a
/// few tabs open; with one worker per core, more requests in flight would not compute
/// that client's work sooner, only queue it. And it takes 32 clients at their limit to
/// fill the server's 256 places.
pub const PER_CLIENT: usize = 8;

/// The session cookie's name (the classroom's, `dynlab_classroom_web::session::COOKIE`).
const SESSION_COOKIE: &str = "dynlab_session";

/// Who a request comes from, as the gate counts it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum Key {
    /// A session cookie, hashed.
    Session(u64),
    /// An address (an IPv6 one with its last 64 bits zeroed).
    Address(IpAddr),
    /// No session and no peer address.
    Unknown,
}

/// A request's client and the address it comes from (the same key without a session).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Client {
    pub(crate) key: Key,
    pub(crate) address: Key,
}

impl Client {
    /// The client of a request with these headers from `peer`.
    pub(crate) fn of(
        headers: &HeaderMap,
        peer: Option<IpAddr>,
        trust_proxy: bool,
        hasher: &impl BuildHasher,
    ) -> Self {
        let forwarded = trust_proxy.then(|| forwarded_for(headers)).flatten();
        let address = forwarded
            .or(peer)
            .map_or(Key::Unknown, |a| Key::Address(network(a)));
        let key = session(headers).map_or(address, |s| Key::Session(hasher.hash_one(s)));
        Self { key, address }
    }
}

/// The last address of the `X-Forwarded-For` headers: the one the proxy in front added.
fn forwarded_for(headers: &HeaderMap) -> Option<IpAddr> {
    headers
        .get_all("x-forwarded-for")
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .filter_map(|a| a.trim().parse().ok())
        .next_back()
}

/// The value of the session cookie, if the request carries one.
fn session(headers: &HeaderMap) -> Option<&str> {
    headers
        .get_all(axum::http::header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|pair| pair.trim().split_once('='))
        .find(|(name, value)| *name == SESSION_COOKIE && !value.is_empty())
        .map(|(_, value)| value)
}

/// The address as counted: an IPv6 one by its /64 network (an IPv4 address mapped into
/// IPv6 as the IPv4 address).
fn network(a: IpAddr) -> IpAddr {
    match a {
        IpAddr::V4(_) => a,
        IpAddr::V6(v6) => match v6.to_ipv4_mapped() {
            Some(v4) => IpAddr::V4(v4),
            None => IpAddr::V6((u128::from(v6) & !u128::from(u64::MAX)).into()),
        },
    }
}

/// The gate and the request's client, for a handler that computes.
pub(crate) struct Gate {
    pub(crate) limits: Arc<crate::Limits>,
    pub(crate) client: Client,
}

impl<S: Send + Sync> FromRequestParts<S> for Gate {
    type Rejection = crate::ApiError;

    async fn from_request_parts(parts: &mut Parts, _: &S) -> Result<Self, Self::Rejection> {
        let limits = parts
            .extensions
            .get::<Arc<crate::Limits>>()
            .cloned()
            .ok_or_else(|| crate::ApiError {
                status: axum::http::StatusCode::INTERNAL_SERVER_ERROR,
                message: "the route has no limits (a defect, please report it)".into(),
                field: None,
            })?;
        let peer = parts
            .extensions
            .get::<ConnectInfo<SocketAddr>>()
            .map(|c| c.0.ip());
        let client = Client::of(&parts.headers, peer, limits.trust_proxy, &limits.hasher);
        Ok(Self { limits, client })
    }
}

/// Why a request got no place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Refused {
    /// Its client holds its share already.
    Client(usize),
    /// Its address holds its share already.
    Address(usize),
    /// Every place is taken.
    Full,
}

/// The places: the server's semaphore and the places each client and address holds.
#[derive(Debug)]
pub(crate) struct Places {
    all: Arc<Semaphore>,
    size: usize,
    held: Mutex<Held>,
}

#[derive(Debug, Default)]
struct Held {
    by_client: HashMap<Key, usize>,
    by_address: HashMap<Key, usize>,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // The counts stay consistent through a panic elsewhere: every change is one statement.
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Places {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            all: Arc::new(Semaphore::new(n)),
            size: n,
            held: Mutex::default(),
        }
    }

    /// A place for `client`, if it and its address are within their shares and one is free.
    pub(crate) fn take(
        self: &Arc<Self>,
        client: Client,
        per_client: usize,
        per_address: usize,
    ) -> Result<Place, Refused> {
        let mut held = lock(&self.held);
        let (mine, address) = (
            held.by_client.get(&client.key).copied().unwrap_or(0),
            held.by_address.get(&client.address).copied().unwrap_or(0),
        );
        if mine >= per_client {
            return Err(Refused::Client(per_client));
        }
        if address >= per_address {
            return Err(Refused::Address(per_address));
        }
        let permit = self
            .all
            .clone()
            .try_acquire_owned()
            .map_err(|_| Refused::Full)?;
        *held.by_client.entry(client.key).or_default() += 1;
        *held.by_address.entry(client.address).or_default() += 1;
        Ok(Place {
            places: self.clone(),
            client,
            permit: Some(permit),
        })
    }

    /// The places free now.
    #[cfg(test)]
    fn free(&self) -> usize {
        self.all.available_permits()
    }
}

/// One request's place, given back when dropped.
#[derive(Debug)]
pub(crate) struct Place {
    places: Arc<Places>,
    client: Client,
    permit: Option<OwnedSemaphorePermit>,
}

impl Drop for Place {
    fn drop(&mut self) {
        {
            let mut held = lock(&self.places.held);
            let held = &mut *held;
            for (map, key) in [
                (&mut held.by_client, self.client.key),
                (&mut held.by_address, self.client.address),
            ] {
                if let Some(n) = map.get_mut(&key) {
                    *n -= 1;
                    if *n == 0 {
                        map.remove(&key);
                    }
                }
            }
        }
        drop(self.permit.take());
        if self.places.all.available_permits() == self.places.size {
            idle();
        }
    }
}

/// The gate has gone idle (its last request answered): the memory its work freed is
/// handed back to the system, on a blocking thread, at most once per [`IDLE_TRIM_GAP`].
fn idle() {
    static LAST: Mutex<Option<std::time::Instant>> = Mutex::new(None);
    {
        let mut last = lock(&LAST);
        if last.is_some_and(|t| t.elapsed() < IDLE_TRIM_GAP) {
            return;
        }
        *last = Some(std::time::Instant::now());
    }
    match tokio::runtime::Handle::try_current() {
        Ok(runtime) => drop(runtime.spawn_blocking(crate::server::trim_memory)),
        Err(_) => crate::server::trim_memory(),
    }
}

/// The shortest time between two trims when the gate goes idle: a lone client's runs,
/// one after the other, would otherwise trim after each.
const IDLE_TRIM_GAP: std::time::Duration = std::time::Duration::from_secs(1);

/// The workers, handed out in fair shares (see the module notes).
#[derive(Debug)]
pub(crate) struct Workers {
    state: Mutex<Queue>,
}

#[derive(Debug)]
struct Queue {
    free: usize,
    /// Workers computing per client.
    running: HashMap<Key, usize>,
    /// The requests waiting, in the order they came.
    waiting: Vec<Waiter>,
    next_ticket: u64,
    /// When each client with a request computing or waiting was last given a worker
    /// (a count of the workers given).
    served: HashMap<Key, u64>,
    grants: u64,
}

#[derive(Debug)]
struct Waiter {
    ticket: u64,
    client: Key,
    granted: oneshot::Sender<()>,
}

impl Queue {
    /// A worker for `client`.
    fn grant(&mut self, client: Key) {
        self.free -= 1;
        *self.running.entry(client).or_default() += 1;
        self.served.insert(client, self.grants);
        self.grants += 1;
    }

    /// Hands the free workers to the waiting requests in fair order: the client with the
    /// fewest computing first, then the one served longest ago (never is longest), then
    /// the earliest request.
    fn dispatch(&mut self) {
        while self.free > 0 {
            let Some(next) = self
                .waiting
                .iter()
                .enumerate()
                .min_by_key(|(_, w)| {
                    (
                        self.running.get(&w.client).copied().unwrap_or(0),
                        self.served.get(&w.client).copied(),
                        w.ticket,
                    )
                })
                .map(|(i, _)| i)
            else {
                return;
            };
            let w = self.waiting.remove(next);
            self.grant(w.client);
            // A waiter that has gone away gives the worker back when its ticket is
            // dropped (it finds itself no longer waiting).
            let _ = w.granted.send(());
        }
    }

    /// The worker of `client`'s request back, for the next in turn.
    fn give_back(&mut self, client: Key) {
        if let Some(n) = self.running.get_mut(&client) {
            *n -= 1;
            if *n == 0 {
                self.running.remove(&client);
            }
        }
        self.free += 1;
        self.forget_if_idle(client);
        self.dispatch();
    }

    /// Forgets when `client` was served once it has nothing computing or waiting, so
    /// the table holds only the clients in the queue.
    fn forget_if_idle(&mut self, client: Key) {
        if !self.running.contains_key(&client) && !self.waiting.iter().any(|w| w.client == client) {
            self.served.remove(&client);
        }
    }
}

impl Workers {
    pub(crate) fn new(n: usize) -> Self {
        Self {
            state: Mutex::new(Queue {
                free: n.max(1),
                running: HashMap::new(),
                waiting: Vec::new(),
                next_ticket: 0,
                served: HashMap::new(),
                grants: 0,
            }),
        }
    }

    /// A worker for `client`, when its turn comes. Cancel-safe: a request dropped while
    /// waiting leaves the queue, and one dropped just after its turn came gives it back.
    pub(crate) async fn acquire(self: &Arc<Self>, client: Key) -> Worker {
        let (ticket, granted) = {
            let mut q = lock(&self.state);
            if q.free > 0 && q.waiting.is_empty() {
                q.grant(client);
                return Worker {
                    workers: self.clone(),
                    client,
                };
            }
            let ticket = q.next_ticket;
            q.next_ticket += 1;
            let (tx, rx) = oneshot::channel();
            q.waiting.push(Waiter {
                ticket,
                client,
                granted: tx,
            });
            (ticket, rx)
        };
        let mut waiting = Ticket {
            workers: self.clone(),
            ticket,
            client,
            done: false,
        };
        // The sender is only dropped after sending (its waiter leaves the queue only
        // through `dispatch`, or through this ticket's drop).
        let _ = granted.await;
        waiting.done = true;
        Worker {
            workers: self.clone(),
            client,
        }
    }

    /// Requests waiting for a worker (for tests).
    #[cfg(test)]
    fn waiting(&self) -> usize {
        lock(&self.state).waiting.len()
    }
}

/// A place in the workers' queue; dropped before its turn, it leaves the queue (or gives
/// back the worker its turn brought).
struct Ticket {
    workers: Arc<Workers>,
    ticket: u64,
    client: Key,
    done: bool,
}

impl Drop for Ticket {
    fn drop(&mut self) {
        if self.done {
            return;
        }
        let mut q = lock(&self.workers.state);
        match q.waiting.iter().position(|w| w.ticket == self.ticket) {
            Some(i) => {
                q.waiting.remove(i);
                q.forget_if_idle(self.client);
            }
            None => q.give_back(self.client),
        }
    }
}

/// A worker, given back (to the next in fair order) when dropped.
pub(crate) struct Worker {
    workers: Arc<Workers>,
    client: Key,
}

impl Drop for Worker {
    fn drop(&mut self) {
        lock(&self.workers.state).give_back(self.client);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;
    use std::collections::hash_map::RandomState;

    fn client(headers: &[(&str, &str)], peer: &str, trust_proxy: bool) -> Client {
        let mut h = HeaderMap::new();
        for (name, value) in headers {
            h.append(
                axum::http::HeaderName::from_bytes(name.as_bytes()).expect("name"),
                HeaderValue::from_str(value).expect("value"),
            );
        }
        let peer = peer.parse().ok();
        Client::of(&h, peer, trust_proxy, &RandomState::new())
    }

    #[test]
    fn a_client_is_its_session_cookie_else_its_address() {
        let hasher = RandomState::new();
        let mut h = HeaderMap::new();
        h.insert(
            "cookie",
            HeaderValue::from_static("a=1; dynlab_session=abc"),
        );
        let peer = Some("10.0.0.1".parse().expect("ip"));
        let one = Client::of(&h, peer, false, &hasher);
        let again = Client::of(&h, Some("10.0.0.2".parse().expect("ip")), false, &hasher);
        assert!(matches!(one.key, Key::Session(_)));
        assert_eq!(one.key, again.key, "the same session from another address");
        assert_ne!(one.address, again.address);
        assert_eq!(one.address, Key::Address("10.0.0.1".parse().expect("ip")));
        // The key is a hash: the value itself is nowhere in the client.
        assert!(!format!("{one:?}").contains("abc"));

        let plain = client(&[("cookie", "other=1")], "10.0.0.1", false);
        assert_eq!(plain.key, plain.address);
        assert_eq!(client(&[], "", false).key, Key::Unknown);
    }

    #[test]
    fn x_forwarded_for_counts_only_behind_a_proxy() {
        let h = [("x-forwarded-for", "1.2.3.4, 5.6.7.8")];
        let proxy = "127.0.0.1";
        assert_eq!(
            client(&h, proxy, false).key,
            Key::Address(proxy.parse().expect("ip"))
        );
        assert_eq!(
            client(&h, proxy, true).key,
            Key::Address("5.6.7.8".parse().expect("ip"))
        );
        // No readable address in the header: the peer.
        assert_eq!(
            client(&[("x-forwarded-for", "nonsense")], proxy, true).key,
            Key::Address(proxy.parse().expect("ip"))
        );
    }

    #[test]
    fn an_ipv6_address_counts_by_its_network() {
        let a = client(&[], "2001:db8:1:2:aaaa::1", false);
        let b = client(&[], "2001:db8:1:2:bbbb::9", false);
        let c = client(&[], "2001:db8:1:3::1", false);
        assert_eq!(a.key, b.key);
        assert_ne!(a.key, c.key);
        let mapped = client(&[], "::ffff:10.0.0.1", false);
        assert_eq!(mapped.key, Key::Address("10.0.0.1".parse().expect("ip")));
    }

    #[test]
    fn a_client_beyond_its_share_is_refused_and_others_are_not() {
        let places = Arc::new(Places::new(10));
        let a = client(&[], "10.0.0.1", false);
        let b = client(&[], "10.0.0.2", false);
        let mine: Vec<Place> = (0..3)
            .map(|_| places.take(a, 3, 5).expect("a place"))
            .collect();
        assert_eq!(places.take(a, 3, 5).err(), Some(Refused::Client(3)));
        let theirs = places.take(b, 3, 5).expect("b's place");
        assert_eq!(places.free(), 6);
        drop(mine);
        assert!(places.take(a, 3, 5).is_ok(), "a's places came back");
        drop(theirs);
        assert_eq!(places.free(), 10);
    }

    #[test]
    fn made_up_sessions_from_one_address_share_the_address_limit() {
        let places = Arc::new(Places::new(10));
        let held: Vec<Place> = (0..5)
            .map(|k| {
                let c = client(
                    &[("cookie", &format!("dynlab_session=made-up-{k}"))],
                    "10.0.0.1",
                    false,
                );
                places.take(c, 3, 5).expect("a place")
            })
            .collect();
        let sixth = client(&[("cookie", "dynlab_session=x")], "10.0.0.1", false);
        assert_eq!(places.take(sixth, 3, 5).err(), Some(Refused::Address(5)));
        let elsewhere = client(&[], "10.0.0.2", false);
        assert!(places.take(elsewhere, 3, 5).is_ok());
        drop(held);
    }

    #[test]
    fn the_server_full_is_refused_as_full() {
        let places = Arc::new(Places::new(1));
        let _one = places.take(client(&[], "10.0.0.1", false), 8, 8);
        assert_eq!(
            places.take(client(&[], "10.0.0.2", false), 8, 8).err(),
            Some(Refused::Full)
        );
    }

    /// A free worker goes to the client with the fewest computing, then to the one served
    /// longest ago, not to the earliest request.
    #[tokio::test]
    async fn a_free_worker_goes_to_the_client_with_the_fewest_computing() {
        let workers = Arc::new(Workers::new(1));
        let (a, b) = (Key::Unknown, Key::Session(1));
        let running = workers.acquire(a).await;
        let order = Arc::new(Mutex::new(Vec::new()));
        let mut tasks = Vec::new();
        for (k, who) in [(0, a), (1, a), (2, a), (3, b)] {
            let (queue, order) = (workers.clone(), order.clone());
            tasks.push(tokio::spawn(async move {
                let w = queue.acquire(who).await;
                lock(&order).push(k);
                drop(w);
            }));
            // Each waits in the queue before the next comes.
            while workers.waiting() < k + 1 {
                tokio::task::yield_now().await;
            }
        }
        drop(running);
        for t in tasks {
            t.await.expect("task");
        }
        // When the worker came free, a's three and b's one were waiting, none of either
        // computing; a had been served, b never: b's goes first, then a's in order.
        let order = lock(&order).clone();
        assert_eq!(order, [3, 0, 1, 2]);
    }

    /// A request dropped while it waits leaves the queue; one dropped once its turn has
    /// come gives the worker back.
    #[tokio::test]
    async fn a_dropped_waiter_leaves_no_worker_behind() {
        let workers = Arc::new(Workers::new(1));
        let running = workers.acquire(Key::Unknown).await;
        let waiting = {
            let workers = workers.clone();
            tokio::spawn(async move { workers.acquire(Key::Session(7)).await })
        };
        while workers.waiting() < 1 {
            tokio::task::yield_now().await;
        }
        waiting.abort();
        let _ = waiting.await;
        assert_eq!(workers.waiting(), 0);
        drop(running);
        let again = tokio::time::timeout(
            std::time::Duration::from_secs(5),
            workers.acquire(Key::Unknown),
        )
        .await;
        assert!(again.is_ok(), "the worker was lost");
    }
}
