//! The tick thread's real-time scheduling (`tick_priority`): `SCHED_FIFO`
//! at the configured priority, set on the calling thread, so that the ticks
//! preempt the machine's ordinary work (the Zenoh runtime's threads keep
//! normal scheduling); and the process's memory locked in RAM
//! (`lock_memory`).

use thread_priority::{
    NormalThreadSchedulePolicy, RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue,
    ThreadSchedulePolicy, set_thread_priority_and_policy, thread_native_id,
    unix::thread_schedule_policy,
};

use crate::NodeError;

/// Runs the calling thread under `SCHED_FIFO` at `priority` (1 to 99).
/// Errors: an out-of-range priority, or the system's refusal (no
/// `CAP_SYS_NICE`, an `rtprio` limit of 0, a non-Linux system).
pub fn set_tick_priority(priority: u8) -> Result<(), NodeError> {
    let refused = |message: String| NodeError::Scheduling { priority, message };
    let value = ThreadPriorityValue::try_from(priority)
        .map_err(|e| refused(format!("not a priority: {e}")))?;
    if priority == 0 {
        return Err(refused("0 is not a real-time priority".into()));
    }
    let fifo = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        fifo,
    )
    .map_err(|e| refused(format!("{e:?}")))
}

/// Locks the process's memory: the pages mapped now and every page mapped
/// later, each when it is first touched (`MCL_CURRENT | MCL_FUTURE |
/// MCL_ONFAULT`, so that thread stacks and reserved buffers are not
/// populated whole). Errors: the system's refusal (no `CAP_IPC_LOCK` and a
/// memlock limit too small, a system without `mlockall`).
pub fn lock_memory() -> Result<(), NodeError> {
    use rustix::mm::{MlockAllFlags, mlockall};
    mlockall(MlockAllFlags::CURRENT | MlockAllFlags::FUTURE | MlockAllFlags::ONFAULT).map_err(|e| {
        NodeError::MemoryLock {
            message: e.to_string(),
        }
    })
}

/// Runs the calling thread under normal scheduling again (the threads a
/// real-time thread spawns inherit its policy).
pub fn set_normal_priority() -> Result<(), NodeError> {
    let normal = ThreadSchedulePolicy::Normal(NormalThreadSchedulePolicy::Other);
    set_thread_priority_and_policy(thread_native_id(), ThreadPriority::Min, normal).map_err(|e| {
        NodeError::Scheduling {
            priority: 0,
            message: format!("{e:?}"),
        }
    })
}

/// Whether the calling thread runs under `SCHED_FIFO`.
pub fn runs_fifo() -> bool {
    matches!(
        thread_schedule_policy(),
        Ok(ThreadSchedulePolicy::Realtime(
            RealtimeThreadSchedulePolicy::Fifo
        ))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn locked_kib() -> u64 {
        std::fs::read_to_string("/proc/self/status")
            .ok()
            .and_then(|s| {
                s.lines()
                    .find(|l| l.starts_with("VmLck:"))
                    .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
            })
            .unwrap_or(0)
    }

    #[test]
    fn memory_is_locked_when_the_system_allows_it_else_a_typed_refusal() {
        match lock_memory() {
            Ok(()) => {
                // the pages present now are locked, and a page touched
                // later is locked when touched
                let before = locked_kib();
                assert!(before > 0, "VmLck {before} kB after mlockall");
                let mut fresh = vec![0u8; 4 << 20];
                fresh.iter_mut().step_by(4096).for_each(|b| *b = 1);
                std::hint::black_box(&mut fresh);
                assert!(locked_kib() >= before + 3 * 1024, "{} kB", locked_kib());
                drop(fresh);
                rustix::mm::munlockall().unwrap();
            }
            Err(NodeError::MemoryLock { message }) => assert!(!message.is_empty()),
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn fifo_when_the_system_allows_it_else_a_typed_refusal() {
        // on a thread of its own: the test runner's threads stay as they are
        std::thread::spawn(|| {
            assert!(!runs_fifo());
            match set_tick_priority(10) {
                Ok(()) => {
                    assert!(runs_fifo());
                    // what it spawns is inherited, and set back
                    std::thread::spawn(|| {
                        assert!(runs_fifo());
                        set_normal_priority().unwrap();
                        assert!(!runs_fifo());
                    })
                    .join()
                    .unwrap();
                }
                // an unprivileged user: refused, named, nothing changed
                Err(NodeError::Scheduling {
                    priority: 10,
                    message,
                }) => {
                    assert!(!message.is_empty());
                    assert!(!runs_fifo());
                }
                Err(e) => panic!("{e}"),
            }
            assert!(matches!(
                set_tick_priority(0),
                Err(NodeError::Scheduling { priority: 0, .. })
            ));
            assert!(matches!(
                set_tick_priority(100),
                Err(NodeError::Scheduling { priority: 100, .. })
            ));
        })
        .join()
        .unwrap();
    }
}
