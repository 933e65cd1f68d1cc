//! Undo and redo of what the user changes about a calculation: the parameters, the
//! conventions and the reading options. A drag of a slider is one step, not one per frame. The
//! history belongs to a data set and starts afresh with new files.

use handeye::Config;

use super::HandeyeApp;
use handeye::input::Reading;

/// How many steps back the history keeps.
const DEPTH: usize = 200;

/// What one step restores.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub config: Config,
    pub reading: Reading,
}

/// The steps before and after the state on screen.
#[derive(Debug, Default)]
pub struct History {
    undo: Vec<State>,
    redo: Vec<State>,
    /// The state at the end of the last frame.
    seen: Option<State>,
    /// A press of the pointer already made a step: the rest of its drag is the same step.
    pressed_step: bool,
}

impl History {
    /// Forgets every step (new data).
    pub fn clear(&mut self) {
        *self = History::default();
    }

    /// Takes a state the program set (not the user) as the one on screen.
    pub fn resync(&mut self, state: State) {
        if self.seen.is_some() {
            self.seen = Some(state);
        }
    }

    /// Whether there is a step to undo, and to redo.
    pub fn can(&self) -> (bool, bool) {
        (!self.undo.is_empty(), !self.redo.is_empty())
    }

    /// Called once a frame with the state after the frame's changes.
    pub fn observe(&mut self, state: State, pointer_down: bool) {
        match self.seen.take() {
            Some(before) if before != state => {
                if !(pointer_down && self.pressed_step) {
                    self.undo.push(before);
                    if self.undo.len() > DEPTH {
                        self.undo.remove(0);
                    }
                    self.redo.clear();
                }
                self.pressed_step = pointer_down;
            }
            _ => {
                if !pointer_down {
                    self.pressed_step = false;
                }
            }
        }
        self.seen = Some(state);
    }

    fn step(&mut self, back: bool, now: State) -> Option<State> {
        let (from, to) = if back {
            (&mut self.undo, &mut self.redo)
        } else {
            (&mut self.redo, &mut self.undo)
        };
        let state = from.pop()?;
        to.push(now);
        self.seen = Some(state.clone());
        Some(state)
    }
}

impl HandeyeApp {
    /// The state the history records.
    pub fn history_state(&self) -> State {
        State {
            config: self.settings.config.clone(),
            reading: self.settings.reading,
        }
    }

    /// Undoes the last change (Ctrl+Z).
    pub fn undo(&mut self) {
        let now = self.history_state();
        if let Some(state) = self.history.step(true, now) {
            self.restore(state);
        }
    }

    /// Redoes an undone change (Ctrl+Shift+Z).
    pub fn redo(&mut self) {
        let now = self.history_state();
        if let Some(state) = self.history.step(false, now) {
            self.restore(state);
        }
    }

    /// Applies a state: the files are read again when the reading changed, paired again when
    /// the conventions or the time offset did.
    fn restore(&mut self, state: State) {
        let before = self.history_state();
        self.settings.config = state.config.clone();
        self.settings.reading = state.reading;
        if before.reading != state.reading {
            self.loaded.declare((
                handeye::detect::Declared::all(state.config.conventions),
                handeye::detect::Mode::Given,
            ));
            self.reread();
        } else if before.config.conventions != state.config.conventions
            || before.config.time_offset != state.config.time_offset
        {
            self.loaded.declare((
                handeye::detect::Declared::all(state.config.conventions),
                handeye::detect::Mode::Given,
            ));
            self.repair();
        }
        // Re-pairing may not move anything the user set.
        self.settings.config = state.config;
        self.history.seen = Some(self.history_state());
    }
}
