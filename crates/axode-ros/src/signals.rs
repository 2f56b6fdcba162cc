//! SIGINT and SIGTERM are taken by the main thread only. The node's shutdown (DELETEALL
//! of its markers, DDS entities disposed, files closed) runs on the main thread once the
//! handler has set the stop flag; a process-directed signal may be delivered to any
//! thread that does not block it, and a RustDDS event-loop thread interrupted in
//! `epoll_wait` ends (measured: attaching `strace` interrupts both RustDDS threads and
//! they exit, leaving the node without DDS). So the main thread blocks the two signals
//! while the middleware, spinner and logger threads are created (they inherit the mask)
//! and unblocks them before its loop; a signal that arrives in between is pending and
//! delivered then.

/// The stop signals, blocked on this thread until [`StopSignalsBlocked::unblock`] (or
/// drop).
pub struct StopSignalsBlocked {
    set: libc::sigset_t,
    active: bool,
}

/// Blocks SIGINT and SIGTERM on the calling thread (threads it spawns inherit that).
pub fn block_stop_signals() -> std::io::Result<StopSignalsBlocked> {
    // SAFETY: sigset_t is plain data initialised by sigemptyset before use, and
    // pthread_sigmask only changes this thread's mask.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        libc::sigaddset(&mut set, libc::SIGINT);
        libc::sigaddset(&mut set, libc::SIGTERM);
        let rc = libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut());
        if rc != 0 {
            return Err(std::io::Error::from_raw_os_error(rc));
        }
        Ok(StopSignalsBlocked { set, active: true })
    }
}

impl StopSignalsBlocked {
    /// Unblocks the two signals on this thread (a pending one is delivered now).
    pub fn unblock(mut self) {
        self.release();
    }

    fn release(&mut self) {
        if self.active {
            self.active = false;
            // SAFETY: as above; `set` was filled by block_stop_signals.
            unsafe {
                libc::pthread_sigmask(libc::SIG_UNBLOCK, &self.set, std::ptr::null_mut());
            }
        }
    }
}

impl Drop for StopSignalsBlocked {
    fn drop(&mut self) {
        self.release();
    }
}

/// The blocked-signal mask (`SigBlk`) of thread `tid` of process `pid`, from /proc.
pub fn blocked_mask(pid: u32, tid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/task/{tid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("SigBlk:"))?;
    u64::from_str_radix(line.trim_start_matches("SigBlk:").trim(), 16).ok()
}

/// The bits of SIGINT and SIGTERM in a /proc signal mask (signal n is bit n - 1).
pub const STOP_SIGNAL_BITS: u64 = (1 << (libc::SIGINT - 1)) | (1 << (libc::SIGTERM - 1));

#[cfg(test)]
mod tests {
    use super::*;

    fn this_tid() -> u32 {
        // The task id of the calling thread: /proc/thread-self links to it.
        let link = std::fs::read_link("/proc/thread-self").unwrap();
        link.file_name().unwrap().to_str().unwrap().parse().unwrap()
    }

    #[test]
    fn threads_spawned_while_blocked_keep_the_signals_blocked() {
        let pid = std::process::id();
        let guard = block_stop_signals().unwrap();
        let mask = blocked_mask(pid, this_tid()).unwrap();
        assert_eq!(mask & STOP_SIGNAL_BITS, STOP_SIGNAL_BITS);
        let child = std::thread::spawn(move || blocked_mask(pid, this_tid()).unwrap());
        guard.unblock();
        assert_eq!(blocked_mask(pid, this_tid()).unwrap() & STOP_SIGNAL_BITS, 0);
        let child_mask = child.join().unwrap();
        assert_eq!(
            child_mask & STOP_SIGNAL_BITS,
            STOP_SIGNAL_BITS,
            "{child_mask:x}"
        );
    }
}
