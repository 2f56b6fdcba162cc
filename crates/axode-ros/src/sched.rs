//! Real-time scheduling of the node (parameter `thread_priority`), as ros2_control's
//! controller_manager offers with its own `thread_priority`: with a priority P in 1..=99
//! the main thread switches to `SCHED_FIFO` at P before it creates the DDS participant,
//! the spinner and the logger, so every thread of the node runs so (like
//! `chrt -f P axode_node`). A FIFO thread is not preempted by the normal processes of the
//! machine (a Python peer, a browser, a build), which takes the tail off the node's
//! latency; the kernel's RT throttling (`/proc/sys/kernel/sched_rt_runtime_us`) still
//! leaves the other processes their share. Needs `CAP_SYS_NICE` or an `rtprio` limit
//! (`/etc/security/limits.conf`, e.g. `@realtime - rtprio 99`); without it the node warns
//! and runs with normal scheduling.
//!
//! CPU affinity of the node (parameter `cpu_affinity`, as ros2_control's controller_manager
//! has it): the main thread takes the given CPUs before it creates any other thread, so the
//! DDS threads, the spinner and the logger share them (like `taskset -c LIST axode_node`).
//! On one CPU, the hand-overs between the node's threads (DDS receive -> main loop -> DDS
//! send) stay on that CPU, without a wake-up of another CPU (an inter-processor interrupt:
//! on a virtual machine, an exit to the hypervisor); the latency benchmark in the README
//! measures what that gives.

/// The highest `SCHED_FIFO` priority on Linux.
pub const MAX_PRIORITY: u8 = 99;

/// Switches the calling thread to `SCHED_FIFO` at `priority` (1..=99); the threads it
/// creates afterwards inherit the policy and priority.
pub fn set_fifo_priority(priority: u8) -> std::io::Result<()> {
    if priority == 0 || priority > MAX_PRIORITY {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("a SCHED_FIFO priority is 1..={MAX_PRIORITY}, not {priority}"),
        ));
    }
    let param = libc::sched_param {
        sched_priority: i32::from(priority),
    };
    // SAFETY: `param` is a valid sched_param; pid 0 is the calling thread.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// The number of CPUs a CPU set can name (`CPU_SETSIZE`): CPU numbers are `0..MAX_CPUS`.
pub const MAX_CPUS: usize = libc::CPU_SETSIZE as usize;

/// Restricts the calling thread to the CPUs `cpus` (numbers as in `/proc/cpuinfo`); the
/// threads it creates afterwards inherit the set. Returns the CPUs the thread may run on
/// afterwards (the kernel drops those that are offline or not permitted, e.g. outside a
/// cgroup's cpuset; an error if none is left).
pub fn set_cpu_affinity(cpus: &[usize]) -> std::io::Result<Vec<usize>> {
    if cpus.is_empty() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "an empty CPU list",
        ));
    }
    if let Some(c) = cpus.iter().find(|c| **c >= MAX_CPUS) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("CPU {c} is not below {MAX_CPUS}"),
        ));
    }
    // SAFETY: a zeroed cpu_set_t is the empty set; CPU_SET is given numbers below
    // CPU_SETSIZE; pid 0 is the calling thread and the size is the set's.
    let rc = unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &c in cpus {
            libc::CPU_SET(c, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
    };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    cpu_affinity()
}

/// The CPUs the calling thread may run on.
pub fn cpu_affinity() -> std::io::Result<Vec<usize>> {
    // SAFETY: the kernel fills the zeroed set; CPU_ISSET reads numbers below CPU_SETSIZE.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok((0..MAX_CPUS)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The calling thread's policy and priority: `(SCHED_FIFO, P)`, `(SCHED_OTHER, 0)`, ...
    fn current() -> (i32, i32) {
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: pid 0 is the calling thread; `param` is written by the kernel.
        unsafe {
            let policy = libc::sched_getscheduler(0);
            libc::sched_getparam(0, &mut param);
            (policy, param.sched_priority)
        }
    }

    #[test]
    fn out_of_range_priorities_are_refused_before_the_kernel() {
        for p in [0, 100, 255] {
            let e = set_fifo_priority(p).unwrap_err();
            assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput, "{p}");
        }
        assert_ne!(current().0, libc::SCHED_FIFO);
    }

    #[test]
    fn a_permitted_priority_is_taken_by_the_thread_and_inherited() {
        // On its own thread: the test harness's threads keep normal scheduling.
        let out = std::thread::spawn(|| match set_fifo_priority(3) {
            Ok(()) => {
                let child = std::thread::spawn(current).join().unwrap();
                Some((current(), child))
            }
            // Not permitted here (EPERM: no CAP_SYS_NICE, no rtprio limit): nothing
            // changed.
            Err(e) => {
                assert_ne!(current().0, libc::SCHED_FIFO, "{e}");
                None
            }
        })
        .join()
        .unwrap();
        if let Some((me, child)) = out {
            assert_eq!(me, (libc::SCHED_FIFO, 3));
            assert_eq!(child, (libc::SCHED_FIFO, 3));
        }
    }

    #[test]
    fn an_affinity_is_taken_by_the_thread_and_inherited() {
        let allowed = cpu_affinity().unwrap();
        assert!(!allowed.is_empty());
        let last = *allowed.last().unwrap();
        // On its own thread: the test harness's threads keep their CPUs.
        let (got, child) = std::thread::spawn(move || {
            let got = set_cpu_affinity(&[last]).unwrap();
            let child = std::thread::spawn(|| cpu_affinity().unwrap())
                .join()
                .unwrap();
            (got, child)
        })
        .join()
        .unwrap();
        assert_eq!(got, vec![last]);
        assert_eq!(child, vec![last]);
        assert_eq!(cpu_affinity().unwrap(), allowed);
    }

    #[test]
    fn impossible_cpu_sets_are_errors_and_change_nothing() {
        let allowed = cpu_affinity().unwrap();
        std::thread::spawn(move || {
            let e = set_cpu_affinity(&[]).unwrap_err();
            assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
            let e = set_cpu_affinity(&[MAX_CPUS]).unwrap_err();
            assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput, "{e}");
            // A CPU the machine does not have: the kernel refuses (EINVAL).
            let absent = (0..MAX_CPUS).rev().find(|c| !allowed.contains(c)).unwrap();
            assert!(set_cpu_affinity(&[absent]).is_err());
            assert_eq!(cpu_affinity().unwrap(), allowed);
            // With one CPU it has, the absent one is dropped.
            assert_eq!(
                set_cpu_affinity(&[allowed[0], absent]).unwrap(),
                vec![allowed[0]]
            );
        })
        .join()
        .unwrap();
    }
}
