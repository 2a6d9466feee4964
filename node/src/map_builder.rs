//! The map builder: one worker thread that builds `W(q)` off the tick,
//! newest request first.
//!
//! Maps can arrive faster than `W(q)` of one builds (a 4 M-cell map takes
//! seconds and hundreds of MB). The builder holds at most one request
//! waiting beside the one it builds: a new request replaces the waiting
//! one (newest wins), so memory is bounded by one build in flight, one grid
//! waiting and the installed map, and the thread count by one. Every
//! finished build is handed over, so the newest *finished* map can be
//! installed while a newer one is still building.

use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::thread::JoinHandle;

/// What the worker shares with the submitter.
#[derive(Debug)]
struct Slot<R> {
    /// The request waiting for the worker (the newest).
    waiting: Option<R>,
    /// Requests replaced before the worker took them.
    replaced: u64,
    /// The submitter is gone: the worker ends after its current build.
    closed: bool,
}

/// One worker building the newest request (see the module docs).
#[derive(Debug)]
pub struct MapBuilder<R> {
    shared: Arc<(Mutex<Slot<R>>, Condvar)>,
    worker: Option<JoinHandle<()>>,
}

impl<R: Send + 'static> MapBuilder<R> {
    /// Starts the worker: `build` runs on it for each request it takes.
    pub fn spawn<F>(mut build: F) -> std::io::Result<Self>
    where
        F: FnMut(R) + Send + 'static,
    {
        let shared = Arc::new((
            Mutex::new(Slot {
                waiting: None,
                replaced: 0,
                closed: false,
            }),
            Condvar::new(),
        ));
        let theirs = Arc::clone(&shared);
        let worker = std::thread::Builder::new()
            .name("lbcbf-map-build".into())
            .spawn(move || {
                loop {
                    let request = {
                        let (lock, ready) = &*theirs;
                        let mut slot = lock.lock().unwrap_or_else(PoisonError::into_inner);
                        loop {
                            if let Some(r) = slot.waiting.take() {
                                break r;
                            }
                            if slot.closed {
                                return;
                            }
                            slot = ready.wait(slot).unwrap_or_else(PoisonError::into_inner);
                        }
                    };
                    build(request);
                }
            })?;
        Ok(Self {
            shared,
            worker: Some(worker),
        })
    }

    /// Hands `request` to the worker, replacing a request still waiting.
    pub fn submit(&self, request: R) {
        let (lock, ready) = &*self.shared;
        let mut slot = lock.lock().unwrap_or_else(PoisonError::into_inner);
        if slot.waiting.replace(request).is_some() {
            slot.replaced += 1;
        }
        ready.notify_one();
    }

    /// Requests replaced by newer ones before the worker took them.
    pub fn replaced(&self) -> u64 {
        let (lock, _) = &*self.shared;
        lock.lock().unwrap_or_else(PoisonError::into_inner).replaced
    }

    /// Closes the builder and waits for the worker to finish its current
    /// build (the waiting request, if any, is dropped).
    pub fn join(mut self) {
        self.close();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

impl<R> MapBuilder<R> {
    fn close(&self) {
        let (lock, ready) = &*self.shared;
        let mut slot = lock.lock().unwrap_or_else(PoisonError::into_inner);
        slot.closed = true;
        slot.waiting = None;
        ready.notify_one();
    }
}

impl<R> Drop for MapBuilder<R> {
    /// Closes the builder without waiting for the worker (a build in
    /// flight must not hold up the node's exit and its last stop).
    fn drop(&mut self) {
        self.close();
    }
}
