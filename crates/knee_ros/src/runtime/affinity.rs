//! CPU placement: with [`NodeConfig::physics_cpu`](super::NodeConfig) the physics thread
//! gets one CPU to itself and every other thread of the process (publishing and its
//! serialisation, subscriptions, parameter services, the DDS stack's threads) moves off
//! it, so no amount of publishing or of subscribers can take time from the physics.
//! Threads started later inherit their creator's CPUs: the non-physics ones stay off.
//! Linux `sched_setaffinity(2)`; elsewhere the option is refused.

/// The CPUs the calling thread may run on.
fn allowed_cpus() -> std::io::Result<Vec<usize>> {
    // SAFETY: a zeroed cpu_set_t is the empty set, which sched_getaffinity fills for the
    // calling thread (pid 0); CPU_ISSET only reads inside it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok((0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect())
    }
}

/// Restrict thread `tid` (0: the calling thread) to `cpus`.
fn set_cpus(tid: libc::pid_t, cpus: &[usize]) -> std::io::Result<()> {
    // SAFETY: as above; CPU_SET writes inside the set, sched_setaffinity reads it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &c in cpus {
            libc::CPU_SET(c, &mut set);
        }
        if libc::sched_setaffinity(tid, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
    }
    Ok(())
}

/// The thread ids of this process.
fn threads() -> std::io::Result<Vec<libc::pid_t>> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc/self/task")? {
        if let Some(tid) = e?.file_name().to_str().and_then(|s| s.parse().ok()) {
            out.push(tid);
        }
    }
    Ok(out)
}

/// Check that `cpu` can be given to the physics alone: the process may run on it and on
/// at least one other CPU. Says why not.
pub(crate) fn check(cpu: usize) -> Result<(), String> {
    let allowed = allowed_cpus().map_err(|e| format!("sched_getaffinity: {e}"))?;
    if !allowed.contains(&cpu) {
        return Err(format!(
            "physics CPU {cpu} is not one this process may run on ({allowed:?})"
        ));
    }
    if allowed.len() < 2 {
        return Err(format!(
            "physics CPU {cpu}: the process may run on that CPU only, so nothing else could move off it"
        ));
    }
    Ok(())
}

/// Called on the physics thread: pin it to `cpu` and move every other thread of the
/// process to the remaining CPUs it was allowed. Returns those CPUs.
pub(crate) fn isolate_calling_thread(cpu: usize) -> Result<Vec<usize>, String> {
    check(cpu)?;
    let rest: Vec<usize> = allowed_cpus()
        .map_err(|e| format!("sched_getaffinity: {e}"))?
        .into_iter()
        .filter(|&c| c != cpu)
        .collect();
    // SAFETY: gettid(2) has no preconditions.
    let me = unsafe { libc::syscall(libc::SYS_gettid) } as libc::pid_t;
    set_cpus(0, &[cpu]).map_err(|e| format!("pinning the physics to CPU {cpu}: {e}"))?;
    for tid in threads().map_err(|e| format!("/proc/self/task: {e}"))? {
        if tid != me {
            // a thread that ended meanwhile is gone (ESRCH): nothing to move
            match set_cpus(tid, &rest) {
                Ok(()) => {}
                Err(e) if e.raw_os_error() == Some(libc::ESRCH) => {}
                Err(e) => return Err(format!("moving thread {tid} off CPU {cpu}: {e}")),
            }
        }
    }
    Ok(rest)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a machine with two or more CPUs: a thread isolated on one CPU runs there
    /// alone, and a thread that existed before (this test's) is moved to the others.
    #[test]
    fn the_isolated_thread_has_its_cpu_and_the_others_do_not() {
        let allowed = allowed_cpus().unwrap();
        if allowed.len() < 2 {
            eprintln!("one CPU only: nothing to check");
            return;
        }
        let cpu = allowed[0];
        let (tx, rx) = std::sync::mpsc::channel();
        let h = std::thread::spawn(move || {
            let rest = isolate_calling_thread(cpu).unwrap();
            tx.send((allowed_cpus().unwrap(), rest)).unwrap();
        });
        let (mine, rest) = rx.recv().unwrap();
        h.join().unwrap();
        assert_eq!(mine, vec![cpu]);
        assert_eq!(
            allowed_cpus().unwrap(),
            rest,
            "the test thread was moved off"
        );
        assert!(!rest.contains(&cpu) && !rest.is_empty());
        // and back, for the other tests of this process
        for tid in threads().unwrap() {
            let _ = set_cpus(tid, &allowed);
        }
        assert!(check(10_000).is_err());
    }
}
