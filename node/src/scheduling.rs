//! The tick thread's real-time scheduling (`tick_priority`): `SCHED_FIFO`
//! at the configured priority, set on the calling thread, so that the ticks
//! preempt the machine's ordinary work (the Zenoh runtime's threads keep
//! normal scheduling).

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
