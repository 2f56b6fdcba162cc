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
}
