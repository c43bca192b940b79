//! Threads that step a [`VecEnv`](super::VecEnv)'s envs call after call, each keeping its
//! share of them, the caller stepping the first share itself.
//!
//! Why not a rayon pool: a VecEnv call is short (16 envs are about a millisecond) and comes
//! again soon, after the caller's own work on the batch (a Python agent converting it).
//! Rayon's idle workers fall asleep within microseconds, so every call paid a futex wake
//! of a sleeping thread and another of the caller, and its work stealing moved envs
//! between cores from call to call: from Python, 2 envs stepped slower on 2 threads than
//! on 1 (0.73x). Here each thread steps the same envs every call (their caches stay
//! warm) and then takes what is left of a late thread's, the caller does a share instead
//! of waiting, and an idle worker of a caller that comes back quickly spins for [`SPIN`]
//! before it parks, so the next call finds it awake.

use std::any::Any;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering::SeqCst};
use std::sync::{Arc, Mutex};
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

/// How long an idle worker waits awake for the next call before it parks, when the last
/// gap between calls was no longer: longer than the gap of a caller that only converts
/// the batch (a Python loop, a few hundred us), while a caller that goes on to other work
/// (a learning step, tens of ms) finds its workers parked at once, not spinning on a core
/// that work wants (spinning there made a training step's env part 30% slower).
pub const SPIN: Duration = Duration::from_millis(1);

/// A call's work, `share -> ()`, behind a thin pointer so one atomic store publishes it.
type Task<'a> = &'a (dyn Fn(usize) + Sync);

struct Shared {
    /// Bumped to start a call; workers wait for it to move.
    call: AtomicU64,
    /// The current call's task: a `*const Task` that lives until the call returns.
    task: AtomicPtr<()>,
    /// Workers still busy with the current call.
    busy: AtomicUsize,
    stop: AtomicBool,
    /// The first panic of a worker in the current call, resumed on the caller.
    panic: Mutex<Option<Box<dyn Any + Send>>>,
    /// Per worker: parked (or about to park), so the caller must unpark it.
    parked: Vec<AtomicBool>,
}

/// `workers` threads plus the caller: `shares()` = workers + 1 shares per call.
pub struct Lockstep {
    shared: Arc<Shared>,
    handles: Vec<JoinHandle<()>>,
}

impl Lockstep {
    /// A pool for `threads` shares (`threads - 1` worker threads; `threads >= 2`).
    pub fn new(threads: usize) -> Self {
        assert!(
            threads >= 2,
            "one thread steps on the caller, without a pool"
        );
        let workers = threads - 1;
        let shared = Arc::new(Shared {
            call: AtomicU64::new(0),
            task: AtomicPtr::new(std::ptr::null_mut()),
            busy: AtomicUsize::new(0),
            stop: AtomicBool::new(false),
            panic: Mutex::new(None),
            parked: (0..workers).map(|_| AtomicBool::new(false)).collect(),
        });
        let handles = (0..workers)
            .map(|w| {
                let shared = Arc::clone(&shared);
                thread::Builder::new()
                    .name(format!("skirmish-env-{}", w + 1))
                    .spawn(move || work_loop(&shared, w))
                    .expect("an env thread")
            })
            .collect();
        Self { shared, handles }
    }

    pub fn shares(&self) -> usize {
        self.handles.len() + 1
    }

    /// Runs `work(i)` for every `i` in `0..n` once, in parallel. Share s is
    /// `[s n / shares, (s + 1) n / shares)`, claimed one index at a time through its
    /// cursor: each thread runs its own share first, then claims what is left of the
    /// others', so a thread that wakes late (about a millisecond for an idle core of these
    /// VMs) does not hold the call up.
    pub fn for_each(&self, n: usize, work: impl Fn(usize) + Sync) {
        let shares = self.shares();
        let end = |share: usize| (share + 1) * n / shares;
        let cursors: Vec<AtomicUsize> = (0..shares)
            .map(|share| AtomicUsize::new(share * n / shares))
            .collect();
        self.run(|me| {
            for share in (me..shares).chain(0..me) {
                loop {
                    let i = cursors[share].fetch_add(1, SeqCst);
                    if i >= end(share) {
                        break;
                    }
                    work(i);
                }
            }
        });
    }

    /// Runs `task(share)` for every share at once, share 0 on the caller, and returns
    /// when all are done; a panic in any share is resumed here after all have finished.
    fn run(&self, task: impl Fn(usize) + Sync) {
        let task: Task<'_> = &task;
        let shared = &*self.shared;
        shared.busy.store(self.handles.len(), SeqCst);
        shared
            .task
            .store(&task as *const Task<'_> as *mut (), SeqCst);
        shared.call.fetch_add(1, SeqCst);
        for (w, parked) in shared.parked.iter().enumerate() {
            if parked.load(SeqCst) {
                self.handles[w].thread().unpark();
            }
        }
        let mine = panic::catch_unwind(AssertUnwindSafe(|| task(0)));
        // `task` is borrowed by the workers until `busy` is 0: wait, whatever happened.
        let mut spins = 0u32;
        while shared.busy.load(SeqCst) > 0 {
            spins += 1;
            if spins < 1 << 12 {
                std::hint::spin_loop();
            } else {
                // A worker is running its share: give it the core if it needs this one.
                thread::yield_now();
            }
        }
        shared.task.store(std::ptr::null_mut(), SeqCst);
        let theirs = shared
            .panic
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .take();
        if let Err(payload) = mine {
            panic::resume_unwind(payload);
        }
        if let Some(payload) = theirs {
            panic::resume_unwind(payload);
        }
    }
}

fn work_loop(shared: &Shared, worker: usize) {
    let (mut seen, mut spin) = (0u64, false);
    loop {
        let idle = Instant::now();
        let call = wait_for_call(shared, worker, seen, spin);
        if shared.stop.load(SeqCst) {
            return;
        }
        seen = call;
        spin = idle.elapsed() <= SPIN;
        let task = shared.task.load(SeqCst) as *const Task<'_>;
        // SAFETY: `run` published this pointer to a `Task` on its stack before bumping
        // `call`, and neither returns nor touches it again until `busy` reaches 0, which
        // this worker's decrement below comes after.
        let task: Task<'_> = unsafe { *task };
        if let Err(payload) = panic::catch_unwind(AssertUnwindSafe(|| task(worker + 1))) {
            let mut first = shared.panic.lock().unwrap_or_else(|e| e.into_inner());
            first.get_or_insert(payload);
        }
        shared.busy.fetch_sub(1, SeqCst);
    }
}

/// Returns the number of the call after `seen` (or any number once stopping): spins for
/// [`SPIN`] if `spin`, then parks until unparked.
fn wait_for_call(shared: &Shared, worker: usize, seen: u64, spin: bool) -> u64 {
    let started = Instant::now();
    let moved = || {
        let call = shared.call.load(SeqCst);
        (call != seen || shared.stop.load(SeqCst)).then_some(call)
    };
    while spin && started.elapsed() < SPIN {
        for _ in 0..64 {
            if let Some(call) = moved() {
                return call;
            }
            std::hint::spin_loop();
        }
    }
    loop {
        // Flag first, then look again: either the caller sees the flag and unparks, or
        // this sees the new call (both SeqCst), so no call is missed.
        shared.parked[worker].store(true, SeqCst);
        if let Some(call) = moved() {
            shared.parked[worker].store(false, SeqCst);
            return call;
        }
        thread::park();
        shared.parked[worker].store(false, SeqCst);
    }
}

impl Drop for Lockstep {
    fn drop(&mut self) {
        self.shared.stop.store(true, SeqCst);
        for handle in &self.handles {
            handle.thread().unpark();
        }
        for handle in self.handles.drain(..) {
            let _ = handle.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_share_runs_once_a_call() {
        let pool = Lockstep::new(3);
        let counts: Vec<AtomicUsize> = (0..3).map(|_| AtomicUsize::new(0)).collect();
        for call in 0..2_000 {
            if call % 500 == 0 {
                // Long enough for the workers to park: they must wake for the next call.
                thread::sleep(SPIN * 4);
            }
            pool.run(|share| {
                counts[share].fetch_add(1, SeqCst);
            });
        }
        let counts: Vec<usize> = counts.iter().map(|c| c.load(SeqCst)).collect();
        assert_eq!(counts, [2_000; 3]);
    }

    #[test]
    fn for_each_runs_every_index_once_however_many_threads() {
        for (threads, n) in [(2, 0), (2, 1), (2, 17), (4, 3), (3, 64)] {
            let pool = Lockstep::new(threads);
            let counts: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(0)).collect();
            for _ in 0..50 {
                pool.for_each(n, |i| {
                    counts[i].fetch_add(1, SeqCst);
                });
            }
            assert!(
                counts.iter().all(|c| c.load(SeqCst) == 50),
                "{threads} threads, {n}"
            );
        }
    }

    #[test]
    fn a_workers_panic_reaches_the_caller_after_every_share_finished() {
        let pool = Lockstep::new(2);
        let finished = AtomicBool::new(false);
        let result = panic::catch_unwind(AssertUnwindSafe(|| {
            pool.run(|share| {
                if share == 1 {
                    panic!("share 1 failed");
                }
                thread::sleep(Duration::from_millis(20));
                finished.store(true, SeqCst);
            })
        }));
        let payload = result.expect_err("the worker's panic");
        assert_eq!(payload.downcast_ref::<&str>(), Some(&"share 1 failed"));
        assert!(finished.load(SeqCst));
        // The pool still works after a panic.
        let ran = AtomicUsize::new(0);
        pool.run(|_| {
            ran.fetch_add(1, SeqCst);
        });
        assert_eq!(ran.load(SeqCst), 2);
    }
}
