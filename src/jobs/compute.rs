//! The threads jobs compute on, below the server's own CPU priority.
//!
//! A status poll costs microseconds of CPU and is judged by its latency; a job
//! costs seconds of CPU on every core (matching and the writers are
//! data-parallel). On one machine they share the cores, and under equal
//! priority a poll that arrives while the jobs fill every core waits for a time
//! slice: its tail latency becomes the scheduler's, not the query's. So jobs run
//! on a rayon pool of their own whose threads carry a higher nice value. Linux's
//! scheduler weighs nice 10 against nice 0 as 110 to 1024, so a runnable server
//! thread gets a core almost at once, while the jobs still get every cycle the
//! server leaves idle: an idle server loses no throughput to this.
//!
//! The nice value is per thread on Linux (`setpriority(PRIO_PROCESS, tid)`), and
//! raising it needs no privilege. Elsewhere the pool runs at normal priority.

/// A pool of `threads` threads, `nice` steps below the server's priority (0: equal).
pub struct ComputePool {
    pool: rayon::ThreadPool,
}

impl ComputePool {
    pub fn new(threads: usize, nice: i32) -> Result<ComputePool, rayon::ThreadPoolBuildError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|i| format!("dancegraph-job-{i}"))
            .start_handler(move |_| lower_priority(nice))
            .build()?;
        Ok(ComputePool { pool })
    }

    /// Run `f` on the pool: its own `par_iter`s and `join`s stay on the pool's
    /// threads. Blocks the calling thread until `f` returns.
    pub fn run<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }
}

impl std::fmt::Debug for ComputePool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ComputePool")
            .field("threads", &self.pool.current_num_threads())
            .finish()
    }
}

#[cfg(target_os = "linux")]
fn lower_priority(nice: i32) {
    if nice <= 0 {
        return;
    }
    // Relative to the process's own: a server started under `nice` keeps the gap.
    let target = (current_nice() + nice).min(19);
    // SAFETY: a plain syscall on the calling thread's own id.
    let rc = unsafe { libc::setpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t, target) };
    if rc != 0 {
        tracing::warn!(
            nice,
            err = %std::io::Error::last_os_error(),
            "could not lower a job thread's priority; jobs run at the server's"
        );
    }
}

#[cfg(not(target_os = "linux"))]
fn lower_priority(_nice: i32) {}

/// The calling thread's nice value.
#[cfg(target_os = "linux")]
fn current_nice() -> i32 {
    // SAFETY: as above. getpriority can return -1 legitimately; the tests that
    // read it set values ≥ 0.
    unsafe { libc::getpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t) }
}

#[cfg(all(test, target_os = "linux"))]
mod tests {
    use super::*;
    use rayon::prelude::*;

    #[test]
    fn work_and_its_parallel_parts_run_at_the_lower_priority() {
        let own = current_nice();
        let pool = ComputePool::new(2, 10).unwrap();
        let (outer, inner) = pool.run(|| {
            let inner: Vec<i32> = (0..64).into_par_iter().map(|_| current_nice()).collect();
            (current_nice(), inner)
        });
        assert_eq!(outer, (own + 10).min(19));
        assert!(inner.iter().all(|&n| n == (own + 10).min(19)), "{inner:?}");
        // The caller's own priority is untouched.
        assert_eq!(current_nice(), own);
    }

    #[test]
    fn nice_zero_leaves_the_priority_alone() {
        let own = current_nice();
        let pool = ComputePool::new(1, 0).unwrap();
        assert_eq!(pool.run(current_nice), own);
    }
}
