//! The state and the engine together: what the UI holds.

use std::time::{Duration, Instant};

use crate::apply::{Command, apply};
use crate::engine::{Engine, Waker};
use crate::state::State;

/// The workstation: its [`State`] and the [`Engine`] that runs its jobs.
pub struct Workstation {
    /// The state (read it to draw; change it only through [`Workstation::dispatch`]).
    pub state: State,
    engine: Engine,
}

impl Workstation {
    /// A workstation with nothing loaded; `wake` is called whenever a job reports.
    #[must_use]
    pub fn new(wake: Waker) -> Self {
        Self::with_limits(wake, ffp_core::Limits::system())
    }

    /// [`Workstation::new`] whose jobs load, prepare and render within `limits`.
    #[must_use]
    pub fn with_limits(wake: Waker, limits: ffp_core::Limits) -> Self {
        Self {
            state: State::default(),
            engine: Engine::with_limits(wake, limits),
        }
    }

    /// Applies a command and starts the work it asks for.
    pub fn dispatch(&mut self, command: Command) {
        for effect in apply(&mut self.state, command) {
            self.engine.run(effect);
        }
    }

    /// Applies every job event that has arrived; returns how many.
    pub fn pump(&mut self) -> usize {
        let mut n = 0;
        while let Some(e) = self.engine.try_recv() {
            self.dispatch(Command::Job(e));
            n += 1;
        }
        n
    }

    /// Waits until no job is running (or `timeout` passes), applying events as they come; returns
    /// whether everything finished. For tests and scripts; the UI calls [`Workstation::pump`].
    pub fn settle(&mut self, timeout: Duration) -> bool {
        let end = Instant::now() + timeout;
        loop {
            self.pump();
            if !self.state.jobs.busy() {
                return true;
            }
            let left = end.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return false;
            }
            if let Some(e) = self
                .engine
                .recv_timeout(left.min(Duration::from_millis(50)))
            {
                self.dispatch(Command::Job(e));
            }
        }
    }

    /// The engine (for tests that look at cancel flags).
    #[must_use]
    pub fn engine(&self) -> &Engine {
        &self.engine
    }
}
