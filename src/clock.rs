//! What one planner call or one MPC solve costs: the CPU time of the
//! calling thread, s.
//!
//! Not wall-clock time: a sweep often runs beside other work (a build, a
//! second sweep, a niced study on a shared machine), and a thread that is
//! preempted in the middle of a call would charge the planner for the wait.
//! Every call runs on one thread (the learned policy's `torch_threads` is 1
//! unless set otherwise), so on an idle machine the two agree.

use cpu_time::ThreadTime;

/// A stopwatch over the calling thread's CPU time.
pub struct CallTimer(Option<ThreadTime>);

impl CallTimer {
    /// Starts timing. Where the platform has no thread clock the timer
    /// reads 0, so that runtimes are missing rather than wrong.
    pub fn start() -> Self {
        Self(ThreadTime::try_now().ok())
    }

    /// CPU time of this thread since [`CallTimer::start`], s.
    pub fn elapsed_s(&self) -> f64 {
        self.0
            .as_ref()
            .and_then(|t| t.try_elapsed().ok())
            .map_or(0.0, |d| d.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_call_is_charged_its_work_and_not_its_sleep() {
        let timer = CallTimer::start();
        std::thread::sleep(std::time::Duration::from_millis(50));
        let asleep = timer.elapsed_s();
        let mut x = 0u64;
        while timer.elapsed_s() < asleep + 0.02 {
            x = std::hint::black_box(x.wrapping_add(1));
        }
        assert!(asleep < 0.025, "sleeping cost {asleep} s of CPU time");
        assert!(timer.elapsed_s() >= 0.02);
    }
}
