//! The body reader's clock: a request body that fails past the deadline
//! (`server.body_timeout_s`) or when its bytes arrive slower than the minimum rate after a
//! grace period, and how a read that failed so is told from a body that is too large.

use axum::body::Body;
use std::future::Future;

/// A request body that fails once `deadline` has passed, however slowly its bytes trickle in:
/// `server.body_timeout_s` bounds how long one request can hold its connection and memory. It
/// also fails when, after a grace period, its bytes arrive slower than a minimum rate (as
/// Apache's mod_reqtimeout `MinRate`: the body may take `grace` plus one second per
/// `min_rate` bytes received), so that a body trickled at a byte a second does not hold its
/// connection for the whole `body_timeout_s`.
pub struct Deadline {
    inner: Body,
    sleep: std::pin::Pin<Box<tokio::time::Sleep>>,
    rate: Option<RateCheck>,
}

/// The minimum rate a body's bytes must keep after its grace period.
pub struct MinRate {
    /// Bytes per second; 0 turns the check off.
    pub bytes_per_s: u64,
    pub grace: std::time::Duration,
}

struct RateCheck {
    bytes_per_s: u64,
    grace: std::time::Duration,
    started: tokio::time::Instant,
    received: u64,
    next: std::pin::Pin<Box<tokio::time::Sleep>>,
}

impl RateCheck {
    /// When the body is too slow unless more bytes arrive: `grace` plus a second per
    /// `bytes_per_s` received.
    fn due(&self) -> tokio::time::Instant {
        let earned =
            std::time::Duration::from_secs_f64(self.received as f64 / self.bytes_per_s as f64);
        self.started + self.grace + earned.min(std::time::Duration::from_secs(1 << 30))
    }
}

impl Deadline {
    pub fn new(inner: Body, timeout: std::time::Duration, rate: MinRate) -> Deadline {
        let started = tokio::time::Instant::now();
        Deadline {
            inner,
            sleep: Box::pin(tokio::time::sleep(timeout)),
            rate: (rate.bytes_per_s > 0).then(|| RateCheck {
                bytes_per_s: rate.bytes_per_s,
                grace: rate.grace,
                started,
                received: 0,
                next: Box::pin(tokio::time::sleep_until(started + rate.grace)),
            }),
        }
    }
}

/// The error a [`Deadline`] body ends with: past the deadline, or slower than the rate.
#[derive(Debug)]
pub enum BodyTimeout {
    Deadline,
    TooSlow,
}

impl std::fmt::Display for BodyTimeout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            BodyTimeout::Deadline => "the request body did not arrive within server.body_timeout_s",
            BodyTimeout::TooSlow => {
                "the request body arrived slower than server.body_min_rate_bytes_s after its \
                 first server.body_rate_grace_s seconds"
            }
        })
    }
}

impl std::error::Error for BodyTimeout {}

impl http_body::Body for Deadline {
    type Data = bytes::Bytes;
    type Error = axum::BoxError;

    fn poll_frame(
        mut self: std::pin::Pin<&mut Self>,
        cx: &mut std::task::Context<'_>,
    ) -> std::task::Poll<Option<Result<http_body::Frame<Self::Data>, Self::Error>>> {
        let this = &mut *self;
        if this.sleep.as_mut().poll(cx).is_ready() && !this.inner.is_end_stream() {
            return std::task::Poll::Ready(Some(Err(Box::new(BodyTimeout::Deadline))));
        }
        if let Some(rate) = &mut this.rate {
            // The timer fires at the due time as of the last check; bytes received since then
            // move it on.
            while rate.next.as_mut().poll(cx).is_ready() {
                let due = rate.due();
                if tokio::time::Instant::now() >= due {
                    if this.inner.is_end_stream() {
                        break;
                    }
                    return std::task::Poll::Ready(Some(Err(Box::new(BodyTimeout::TooSlow))));
                }
                rate.next.as_mut().reset(due);
            }
        }
        let polled = std::pin::Pin::new(&mut this.inner)
            .poll_frame(cx)
            .map_err(Into::into);
        if let (Some(rate), std::task::Poll::Ready(Some(Ok(frame)))) = (&mut this.rate, &polled)
            && let Some(data) = frame.data_ref()
        {
            rate.received += data.len() as u64;
        }
        polled
    }

    fn is_end_stream(&self) -> bool {
        self.inner.is_end_stream()
    }

    fn size_hint(&self) -> http_body::SizeHint {
        self.inner.size_hint()
    }
}

/// A body error that is a [`Deadline`]'s.
pub(super) fn timed_out(e: &axum::Error) -> Option<&BodyTimeout> {
    let mut source: Option<&(dyn std::error::Error + 'static)> = Some(e);
    while let Some(s) = source {
        if let Some(t) = s.downcast_ref::<BodyTimeout>() {
            return Some(t);
        }
        source = s.source();
    }
    None
}
