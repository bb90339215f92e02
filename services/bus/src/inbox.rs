//! A many-to-one queue from Zenoh's callbacks to the thread that waits on them, in place of
//! `std::sync::mpsc` on the bus's hot path.
//!
//! **Why.** A std channel's `send` wakes a blocked receiver while it still holds the lock of
//! the channel's waiter list; the receiver, woken on the same CPU (a placed run's loop,
//! `services/floe/src/placement.rs`), preempts the sender and at once needs that lock to
//! leave the list. It blocks, the sender runs to release the lock and wakes it again: two
//! extra context switches and two `futex` calls for every sample a member receives. `perf`
//! showed it as `Mutex::lock_contended` under `mpmc::list::Channel::recv`, and `perf sched` as
//! the receive thread waking the service thread twice per sample.
//!
//! Here the sender pushes under the lock, releases it, and only then wakes the receiver, and
//! only when the receiver waits (otherwise no system call at all). The receiver never finds
//! the lock taken by the thread that woke it.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

pub use std::sync::mpsc::RecvTimeoutError;

struct State<T> {
    queue: VecDeque<T>,
    /// The receiver is blocked in [`Inbox::recv_timeout`].
    waiting: bool,
    /// Live [`InboxSender`]s; at zero an empty inbox is disconnected.
    senders: usize,
    /// The [`Inbox`] is gone: sends fail.
    closed: bool,
}

struct Shared<T> {
    state: Mutex<State<T>>,
    wake: Condvar,
}

impl<T> Shared<T> {
    fn lock(&self) -> MutexGuard<'_, State<T>> {
        // A panic while holding the lock cannot leave the queue inconsistent (each step is
        // one push or pop), so a poisoned lock is used as it is.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The receiving end: one thread takes from it.
pub struct Inbox<T> {
    shared: Arc<Shared<T>>,
}

/// A sending end (cloned into every callback).
pub struct InboxSender<T> {
    shared: Arc<Shared<T>>,
}

/// A new inbox and its first sender.
pub fn inbox<T>() -> (InboxSender<T>, Inbox<T>) {
    let shared = Arc::new(Shared {
        state: Mutex::new(State {
            queue: VecDeque::new(),
            waiting: false,
            senders: 1,
            closed: false,
        }),
        wake: Condvar::new(),
    });
    (
        InboxSender {
            shared: shared.clone(),
        },
        Inbox { shared },
    )
}

impl<T> InboxSender<T> {
    /// Queues `v`; gives it back when the inbox is gone.
    pub fn send(&self, v: T) -> Result<(), T> {
        let waiting = {
            let mut s = self.shared.lock();
            if s.closed {
                return Err(v);
            }
            s.queue.push_back(v);
            s.waiting
        };
        // After the lock is released: the woken receiver does not find it taken.
        if waiting {
            self.shared.wake.notify_one();
        }
        Ok(())
    }
}

impl<T> Clone for InboxSender<T> {
    fn clone(&self) -> Self {
        self.shared.lock().senders += 1;
        InboxSender {
            shared: self.shared.clone(),
        }
    }
}

impl<T> Drop for InboxSender<T> {
    fn drop(&mut self) {
        let waiting = {
            let mut s = self.shared.lock();
            s.senders -= 1;
            s.senders == 0 && s.waiting
        };
        if waiting {
            self.shared.wake.notify_one();
        }
    }
}

impl<T> Inbox<T> {
    /// The oldest queued value, waiting up to `timeout` for one; `Disconnected` once the
    /// queue is empty and every sender is gone.
    pub fn recv_timeout(&self, timeout: Duration) -> Result<T, RecvTimeoutError> {
        let deadline = Instant::now().checked_add(timeout);
        let mut s = self.shared.lock();
        loop {
            if let Some(v) = s.queue.pop_front() {
                return Ok(v);
            }
            if s.senders == 0 {
                return Err(RecvTimeoutError::Disconnected);
            }
            let left = match deadline {
                Some(d) => d.saturating_duration_since(Instant::now()),
                None => Duration::MAX,
            };
            if left.is_zero() {
                return Err(RecvTimeoutError::Timeout);
            }
            s.waiting = true;
            s = match self.shared.wake.wait_timeout(s, left) {
                Ok((g, _)) => g,
                Err(e) => e.into_inner().0,
            };
            s.waiting = false;
        }
    }

    /// The oldest queued value, if any, without waiting.
    pub fn try_recv(&self) -> Option<T> {
        self.shared.lock().queue.pop_front()
    }
}

impl<T> Drop for Inbox<T> {
    fn drop(&mut self) {
        let mut s = self.shared.lock();
        s.closed = true;
        s.queue.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_come_out_in_order_from_every_sender() {
        let (tx, rx) = inbox();
        let handles: Vec<_> = (0..4)
            .map(|t| {
                let tx = tx.clone();
                std::thread::spawn(move || {
                    for i in 0..1000 {
                        tx.send((t, i)).unwrap();
                    }
                })
            })
            .collect();
        let mut next = [0; 4];
        for _ in 0..4000 {
            let (t, i) = rx.recv_timeout(Duration::from_secs(10)).expect("a value");
            assert_eq!(i, next[t], "sender {t} out of order");
            next[t] += 1;
        }
        for h in handles {
            h.join().unwrap();
        }
        assert_eq!(next, [1000; 4]);
        assert!(matches!(
            rx.recv_timeout(Duration::from_millis(1)),
            Err(RecvTimeoutError::Timeout)
        ));
    }

    #[test]
    fn a_waiting_receiver_is_woken_and_times_out_otherwise() {
        let (tx, rx) = inbox();
        let t0 = Instant::now();
        assert!(matches!(
            rx.recv_timeout(Duration::from_millis(30)),
            Err(RecvTimeoutError::Timeout)
        ));
        assert!(t0.elapsed() >= Duration::from_millis(30));
        let h = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            tx.send(7).unwrap();
            tx
        });
        assert_eq!(rx.recv_timeout(Duration::from_secs(10)), Ok(7));
        let tx = h.join().unwrap();
        assert_eq!(rx.try_recv(), None);
        drop(tx);
        assert!(matches!(
            rx.recv_timeout(Duration::from_secs(10)),
            Err(RecvTimeoutError::Disconnected)
        ));
    }

    #[test]
    fn the_last_sender_leaving_wakes_a_waiting_receiver() {
        let (tx, rx) = inbox::<u8>();
        let h = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            drop(tx);
        });
        let t0 = Instant::now();
        assert!(matches!(
            rx.recv_timeout(Duration::from_secs(10)),
            Err(RecvTimeoutError::Disconnected)
        ));
        assert!(t0.elapsed() < Duration::from_secs(5));
        h.join().unwrap();
    }

    #[test]
    fn sending_to_a_dropped_inbox_gives_the_value_back() {
        let (tx, rx) = inbox();
        drop(rx);
        assert_eq!(tx.send(3), Err(3));
    }
}
