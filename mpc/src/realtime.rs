//! Thread priorities for a controller on a real robot's clock (Linux). The 1 kHz loop should
//! run under a real-time policy so that no ordinary thread delays a tick; the MPC worker must
//! not, or its solves would starve everything else on its core.

/// Puts the calling thread under the FIFO real-time policy at `priority` (1-99). Needs root or
/// CAP_SYS_NICE (or an rtprio limit); the error says why it was refused.
pub fn set_realtime_priority(priority: i32) -> Result<(), String> {
    #[cfg(target_os = "linux")]
    {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: a plain system call on the calling thread (pid 0) with a valid parameter.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc == 0 {
            Ok(())
        } else {
            Err(format!(
                "SCHED_FIFO priority {priority} refused: {}",
                std::io::Error::last_os_error()
            ))
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = priority;
        Err("real-time priorities are only set on Linux".into())
    }
}

/// Returns the calling thread to the ordinary policy if it inherited a real-time one (the
/// MPC worker, spawned by a real-time loop).
pub(crate) fn leave_realtime_priority() {
    #[cfg(target_os = "linux")]
    {
        // SAFETY: plain system calls on the calling thread (pid 0) with a valid parameter.
        unsafe {
            if libc::sched_getscheduler(0) == libc::SCHED_FIFO {
                let param = libc::sched_param { sched_priority: 0 };
                libc::sched_setscheduler(0, libc::SCHED_OTHER, &param);
            }
        }
    }
}

/// CPU time the calling thread has run so far (Linux; `None` elsewhere). Unlike wall-clock
/// time it does not grow while the thread waits, is preempted, or its CPU is stalled: a
/// serving loop can tell its own work from the machine's delays.
pub fn thread_cpu_time() -> Option<std::time::Duration> {
    #[cfg(target_os = "linux")]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: a plain system call writing into the timespec we own.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        (rc == 0).then(|| std::time::Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32))
    }
    #[cfg(not(target_os = "linux"))]
    {
        None
    }
}
