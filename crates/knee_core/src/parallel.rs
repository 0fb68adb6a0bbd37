//! A second thread for one simulation: a persistent, spin-waiting worker that runs one
//! half of a split piece of work while the calling thread runs the other
//! ([`Worker::join`]).
//!
//! One evaluation of the equations of motion takes 50–500 µs here and is split twice
//! (contact detection in halves of the node list, then pressures and friction per
//! condyle), so the hand-off must cost well under a microsecond. A thread pool woken per
//! job costs tens of microseconds (a futex wake-up and a steal; rayon's `join` from
//! outside its pool was measured at ≈ 30 µs). The worker here is started once, and
//! between jobs it spins (`spin_loop`) for about [`SPIN_BEFORE_PARK`] before it parks,
//! so within a run (jobs every few µs) it is always awake, and a node waiting for its
//! inputs does not keep a core busy.
//!
//! The split work is deterministic: each half writes only its own outputs and the
//! caller merges them in the serial order, so a simulation gives bit-identical results
//! on one thread and on two (tested in `tests/dynamics.rs`).

use std::any::Any;
use std::cell::UnsafeCell;
use std::panic::{catch_unwind, resume_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Most threads one simulation can use (the calling thread and one [`Worker`]).
pub const MAX_THREADS: usize = 2;

/// `Ok` for a thread count a simulation takes (1 or [`MAX_THREADS`]), else a parameter
/// error naming `threads` and the allowed values.
pub fn check_threads(threads: usize) -> crate::Result<()> {
    if (1..=MAX_THREADS).contains(&threads) {
        Ok(())
    } else {
        Err(crate::Error::param(
            "threads",
            format!("{threads}: allowed values are 1 and {MAX_THREADS}"),
        ))
    }
}

/// Cores a group of simulations may take for their second threads (a study's cases
/// when fewer cases than cores are left): shared by clones, claimed one at a time.
#[derive(Debug, Clone, Default)]
pub struct CoreBudget(Arc<std::sync::atomic::AtomicUsize>);

impl CoreBudget {
    /// A budget of `cores` free cores.
    pub fn new(cores: usize) -> CoreBudget {
        CoreBudget(Arc::new(std::sync::atomic::AtomicUsize::new(cores)))
    }

    /// Take one core if one is free.
    pub fn try_claim(&self) -> bool {
        self.0
            .fetch_update(Ordering::AcqRel, Ordering::Acquire, |n| n.checked_sub(1))
            .is_ok()
    }

    /// Give `cores` back (or make them free).
    pub fn release(&self, cores: usize) {
        self.0.fetch_add(cores, Ordering::AcqRel);
    }

    /// Cores free now.
    pub fn free(&self) -> usize {
        self.0.load(Ordering::Acquire)
    }
}

/// Run `a` on a second, scoped thread while this one runs `b`, and return both
/// results; a panic in `a` is resumed here. For one-off work that splits in two (the
/// model's build), not for the evaluations (those use the spinning [`Worker`]).
pub fn join_scoped<A, B, RA, RB>(a: A, b: B) -> (RA, RB)
where
    A: FnOnce() -> RA + Send,
    RA: Send,
    B: FnOnce() -> RB,
{
    std::thread::scope(|s| {
        let ha = s.spawn(a);
        let rb = b();
        let ra = ha.join().unwrap_or_else(|p| resume_unwind(p));
        (ra, rb)
    })
}

/// How long the idle worker spins before it parks.
pub const SPIN_BEFORE_PARK: Duration = Duration::from_millis(2);

const IDLE: u8 = 0;
const READY: u8 = 1;
const DONE: u8 = 2;
const EXIT: u8 = 3;

/// A type-erased `Option<F>` on the caller's stack and the function that takes it and
/// calls it.
#[derive(Clone, Copy)]
struct Job {
    call: unsafe fn(*mut ()),
    data: *mut (),
}

struct Shared {
    state: AtomicU8,
    parked: AtomicBool,
    /// Written by the caller while the worker is idle (before `READY` is released),
    /// read by the worker after it acquired `READY`.
    job: UnsafeCell<Option<Job>>,
    /// Written by the worker before it releases `DONE`, taken by the caller after it
    /// acquired `DONE`.
    panic: UnsafeCell<Option<Box<dyn Any + Send>>>,
}

// SAFETY: the cells are only accessed under the state protocol above: exactly one
// thread owns them at a time, and the hand-overs are release/acquire pairs on `state`.
unsafe impl Sync for Shared {}
// SAFETY: as above; the raw pointer in `job` is only dereferenced while the caller
// blocks in `join`, which keeps its target alive.
unsafe impl Send for Shared {}

/// One worker thread (see the module docs). Dropping it stops the thread.
pub struct Worker {
    shared: Arc<Shared>,
    handle: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for Worker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Worker").finish_non_exhaustive()
    }
}

impl Worker {
    /// Start the worker thread (named `name`). It inherits the calling thread's CPU
    /// affinity.
    pub fn start(name: &str) -> std::io::Result<Worker> {
        let shared = Arc::new(Shared {
            state: AtomicU8::new(IDLE),
            parked: AtomicBool::new(false),
            job: UnsafeCell::new(None),
            panic: UnsafeCell::new(None),
        });
        let s = shared.clone();
        let handle = std::thread::Builder::new()
            .name(name.to_string())
            .spawn(move || run(&s))?;
        Ok(Worker {
            shared,
            handle: Some(handle),
        })
    }

    /// Run `a` on the calling thread and `b` on the worker, both to completion, and
    /// return `a`'s result. A panic in either is raised here after both have finished.
    pub fn join<RA, A: FnOnce() -> RA, B: FnOnce() + Send>(&mut self, a: A, b: B) -> RA {
        /// # Safety
        /// `p` points at a live `Option<B>` that nothing else accesses.
        unsafe fn call<B: FnOnce()>(p: *mut ()) {
            // SAFETY: by the function's contract
            let slot = unsafe { &mut *(p as *mut Option<B>) };
            if let Some(f) = slot.take() {
                f()
            }
        }
        let mut slot = Some(b);
        let job = Job {
            call: call::<B>,
            data: &mut slot as *mut Option<B> as *mut (),
        };
        let sh = &*self.shared;
        debug_assert_eq!(sh.state.load(Ordering::Acquire), IDLE);
        // SAFETY: the worker is idle (the previous join waited for DONE and reset it),
        // so it does not touch the cell until READY is released below.
        unsafe {
            *sh.job.get() = Some(job);
            // a panic left by a join whose own half panicked first
            *sh.panic.get() = None;
        }
        sh.state.store(READY, Ordering::SeqCst);
        if sh.parked.load(Ordering::SeqCst) {
            if let Some(h) = &self.handle {
                h.thread().unpark();
            }
        }
        // Wait for the worker even when `a` panics: `slot` (borrowed by the worker)
        // must outlive its use.
        struct Wait<'a>(&'a Shared);
        impl Drop for Wait<'_> {
            fn drop(&mut self) {
                let mut spins = 0u32;
                while self.0.state.load(Ordering::Acquire) != DONE {
                    spins = spins.wrapping_add(1);
                    if spins.is_multiple_of(1024) {
                        std::thread::yield_now();
                    } else {
                        std::hint::spin_loop();
                    }
                }
                self.0.state.store(IDLE, Ordering::Release);
            }
        }
        let wait = Wait(sh);
        let ra = a();
        drop(wait);
        // SAFETY: DONE was acquired: the worker wrote the cell before releasing it and
        // does not touch it again until the next READY.
        if let Some(p) = unsafe { (*sh.panic.get()).take() } {
            resume_unwind(p);
        }
        ra
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.shared.state.store(EXIT, Ordering::SeqCst);
        if let Some(h) = self.handle.take() {
            h.thread().unpark();
            let _ = h.join();
        }
    }
}

fn run(sh: &Shared) {
    loop {
        let mut since: Option<Instant> = None;
        let mut spins = 0u32;
        loop {
            match sh.state.load(Ordering::Acquire) {
                READY => break,
                EXIT => return,
                _ => {}
            }
            spins = spins.wrapping_add(1);
            if !spins.is_multiple_of(256) {
                std::hint::spin_loop();
                continue;
            }
            let t0 = *since.get_or_insert_with(Instant::now);
            if t0.elapsed() < SPIN_BEFORE_PARK {
                continue;
            }
            sh.parked.store(true, Ordering::SeqCst);
            // the caller stores READY before it reads `parked` (both SeqCst): either it
            // sees `parked` and unparks, or this load sees READY
            if !matches!(sh.state.load(Ordering::SeqCst), READY | EXIT) {
                std::thread::park_timeout(Duration::from_millis(100));
            }
            sh.parked.store(false, Ordering::SeqCst);
            since = None;
        }
        // SAFETY: READY was acquired: the caller wrote the job before releasing it and
        // blocks in `join` until DONE, so the job's data is alive and not shared.
        let job = unsafe { (*sh.job.get()).take() };
        if let Some(job) = job {
            let r = catch_unwind(AssertUnwindSafe(|| unsafe { (job.call)(job.data) }));
            if let Err(p) = r {
                // SAFETY: the caller reads the cell only after acquiring DONE
                unsafe { *sh.panic.get() = Some(p) };
            }
        }
        sh.state.store(DONE, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn join_scoped_runs_the_first_on_another_thread_and_resumes_its_panic() {
        let here = std::thread::current().id();
        let (a, b) = join_scoped(|| std::thread::current().id(), || 7);
        assert!(a != here && b == 7);
        let r = std::panic::catch_unwind(|| join_scoped(|| panic!("boom"), || 1));
        let msg = r.unwrap_err();
        assert_eq!(msg.downcast_ref::<&str>(), Some(&"boom"));
    }

    #[test]
    fn both_halves_run_and_write_their_own_outputs() {
        let mut w = Worker::start("test-worker").unwrap();
        let mut data: Vec<u64> = (0..10_000).collect();
        for round in 0..200u64 {
            let (lo, hi) = data.split_at_mut(5_000);
            let sum_lo = w.join(
                || {
                    lo.iter_mut().for_each(|v| *v += round);
                    lo.iter().sum::<u64>()
                },
                || hi.iter_mut().for_each(|v| *v += 2 * round),
            );
            assert_eq!(sum_lo, data[..5_000].iter().sum::<u64>());
        }
        let shift: u64 = (0..200).sum();
        assert_eq!(data[0], shift);
        assert_eq!(data[9_999], 9_999 + 2 * shift);
    }

    #[test]
    fn a_core_budget_hands_out_what_it_has_and_takes_it_back() {
        let b = CoreBudget::new(1);
        let c = b.clone();
        assert!(c.try_claim());
        assert!(!b.try_claim());
        b.release(2);
        assert_eq!(c.free(), 2);
    }

    #[test]
    fn a_parked_worker_wakes_for_the_next_job() {
        let mut w = Worker::start("test-worker").unwrap();
        std::thread::sleep(SPIN_BEFORE_PARK * 3);
        let mut x = 0;
        w.join(|| (), || x = 7);
        assert_eq!(x, 7);
    }

    #[test]
    fn a_panic_on_the_worker_reaches_the_caller_after_both_halves() {
        let mut w = Worker::start("test-worker").unwrap();
        let mut a_done = false;
        let r = catch_unwind(AssertUnwindSafe(|| {
            w.join(|| a_done = true, || panic!("worker half"));
        }));
        assert!(r.is_err());
        assert!(a_done);
        // the worker is usable again
        let mut y = 0;
        w.join(|| (), || y = 3);
        assert_eq!(y, 3);
    }
}
