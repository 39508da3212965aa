//! The HTTP/1.1 accept loop, with the limits that keep slow and idle clients from exhausting
//! the process's file descriptors (hyper's connections, driven here instead of by
//! `axum::serve`, which sets neither):
//!
//! - **Header timeout**: a connection must deliver a complete request head within
//!   `header_timeout` of being opened, and of finishing its previous response (keep-alive), or
//!   it is closed. A client that sends half a request, or nothing, holds its descriptor that
//!   long and no longer.
//! - **Connection limit**: at most `max_connections` are open. At the limit, a new connection
//!   closes the one that has been idle longest (no request in progress: a half-sent head, or
//!   keep-alive between requests), so a flood of idle connections cannot lock out clients with
//!   real requests; if none is idle, the new connection is closed at once.
//!
//! A connection is busy from the moment its request head is complete until its response body
//! has been sent (an event stream is busy for as long as it lasts).

use std::collections::HashMap;
use std::convert::Infallible;
use std::future::Future;
use std::pin::Pin;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll};
use std::time::{Duration, Instant};

use axum::body::{Body, Bytes};
use axum::Router;
use futures::future::BoxFuture;
use hyper::body::{Frame, Incoming, SizeHint};
use hyper::{Request, Response};
use hyper_util::rt::{TokioIo, TokioTimer};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{watch, Notify};
use tower::ServiceExt;

use crate::telemetry::{metrics, ConnectionClose};

/// The limits of [`serve`].
#[derive(Debug, Clone, Copy)]
pub struct ConnectionLimits {
    pub header_timeout: Duration,
    pub max_connections: usize,
}

/// One open connection, as the limit sees it.
#[derive(Debug)]
struct Conn {
    id: u64,
    /// Requests whose head was read and whose response has not been sent completely.
    in_flight: AtomicUsize,
    /// When the connection last became idle (opened, or a response finished).
    idle_since: Mutex<Instant>,
    /// The limit chose this connection to make room.
    evict: Notify,
}

impl Conn {
    fn is_idle(&self) -> bool {
        self.in_flight.load(Ordering::Acquire) == 0
    }

    fn idle_since(&self) -> Instant {
        self.idle_since
            .lock()
            .map_or_else(|_| Instant::now(), |t| *t)
    }
}

/// Marks a request in progress on its connection until dropped (with the response body).
struct InFlight(Arc<Conn>);

impl InFlight {
    fn start(conn: Arc<Conn>) -> Self {
        conn.in_flight.fetch_add(1, Ordering::AcqRel);
        InFlight(conn)
    }
}

impl Drop for InFlight {
    fn drop(&mut self) {
        if let Ok(mut t) = self.0.idle_since.lock() {
            *t = Instant::now();
        }
        self.0.in_flight.fetch_sub(1, Ordering::AcqRel);
    }
}

/// The open connections.
#[derive(Debug)]
struct Registry {
    open: Mutex<HashMap<u64, Arc<Conn>>>,
    next_id: AtomicU64,
    max: usize,
}

impl Registry {
    /// Registers a new connection, making room by evicting the longest-idle one if the limit
    /// is reached; `None` if every open connection is busy.
    fn admit(&self) -> Option<Arc<Conn>> {
        let mut open = self.open.lock().ok()?;
        if open.len() >= self.max {
            let oldest = open
                .values()
                .filter(|c| c.is_idle())
                .min_by_key(|c| c.idle_since())
                .map(|c| c.id)?;
            if let Some(victim) = open.remove(&oldest) {
                victim.evict.notify_one();
            }
        }
        let conn = Arc::new(Conn {
            id: self.next_id.fetch_add(1, Ordering::Relaxed),
            in_flight: AtomicUsize::new(0),
            idle_since: Mutex::new(Instant::now()),
            evict: Notify::new(),
        });
        open.insert(conn.id, conn.clone());
        Some(conn)
    }

    fn remove(&self, id: u64) {
        if let Ok(mut open) = self.open.lock() {
            open.remove(&id);
        }
    }
}

/// The router as a hyper service that tracks its connection's requests.
#[derive(Clone)]
struct Tracked {
    router: Router,
    conn: Arc<Conn>,
}

impl hyper::service::Service<Request<Incoming>> for Tracked {
    type Response = Response<TrackedBody>;
    type Error = Infallible;
    type Future = BoxFuture<'static, Result<Self::Response, Infallible>>;

    fn call(&self, req: Request<Incoming>) -> Self::Future {
        let in_flight = InFlight::start(self.conn.clone());
        let router = self.router.clone();
        Box::pin(async move {
            let resp = router.oneshot(req.map(Body::new)).await?;
            Ok(resp.map(|body| TrackedBody {
                body,
                _in_flight: in_flight,
            }))
        })
    }
}

/// A response body that keeps its request in flight until it is dropped.
struct TrackedBody {
    body: Body,
    _in_flight: InFlight,
}

impl hyper::body::Body for TrackedBody {
    type Data = Bytes;
    type Error = axum::Error;

    fn poll_frame(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
    ) -> Poll<Option<Result<Frame<Bytes>, axum::Error>>> {
        Pin::new(&mut self.body).poll_frame(cx)
    }

    fn is_end_stream(&self) -> bool {
        self.body.is_end_stream()
    }

    fn size_hint(&self) -> SizeHint {
        self.body.size_hint()
    }
}

/// Serves `router` on `listener` until `shutdown` completes, then lets requests in progress
/// finish (idle connections are closed at once) and returns when every connection is closed.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    limits: ConnectionLimits,
    shutdown: impl Future<Output = ()>,
) {
    let registry = Arc::new(Registry {
        open: Mutex::new(HashMap::new()),
        next_id: AtomicU64::new(0),
        max: limits.max_connections.max(1),
    });
    let (stop, stopped) = watch::channel(false);
    let mut tasks = tokio::task::JoinSet::new();
    tokio::pin!(shutdown);
    loop {
        let accepted = tokio::select! {
            accepted = listener.accept() => accepted,
            _ = &mut shutdown => break,
            Some(_) = tasks.join_next(), if !tasks.is_empty() => continue,
        };
        let stream = match accepted {
            Ok((stream, _)) => stream,
            Err(e) => {
                // Out of descriptors or a connection reset before accept: wait a little
                // rather than spin.
                tracing::warn!(error = %e, "accepting a connection failed");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let Some(conn) = registry.admit() else {
            metrics().connection_closed(ConnectionClose::Refused);
            continue;
        };
        tasks.spawn(serve_connection(
            stream,
            Tracked {
                router: router.clone(),
                conn,
            },
            registry.clone(),
            limits.header_timeout,
            stopped.clone(),
        ));
    }
    let _ = stop.send(true);
    while tasks.join_next().await.is_some() {}
}

async fn serve_connection(
    stream: TcpStream,
    service: Tracked,
    registry: Arc<Registry>,
    header_timeout: Duration,
    mut stop: watch::Receiver<bool>,
) {
    let _ = stream.set_nodelay(true);
    metrics().connection_opened();
    let conn = service.conn.clone();
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        .header_read_timeout(header_timeout);
    let connection = builder.serve_connection(TokioIo::new(stream), service);
    tokio::pin!(connection);
    let mut stopping = false;
    let closed = loop {
        tokio::select! {
            served = connection.as_mut() => {
                break match served {
                    Err(e) if e.is_timeout() => Some(ConnectionClose::HeaderTimeout),
                    _ => None,
                };
            }
            _ = conn.evict.notified() => {
                if conn.is_idle() {
                    break Some(ConnectionClose::Evicted);
                }
                // A request started in the meantime: finish it, then close.
                connection.as_mut().graceful_shutdown();
            }
            _ = stop.wait_for(|s| *s), if !stopping => {
                stopping = true;
                if conn.is_idle() {
                    break None;
                }
                connection.as_mut().graceful_shutdown();
            }
        }
    };
    registry.remove(conn.id);
    metrics().connection_ended(closed);
}
