//! The data set on screen: the inputs it is read from, what the user declared about them and,
//! once paired, the frames the worker computes on.
//!
//! Loading and pairing (app/mod.rs, follow.rs, session.rs, history.rs) are its only writers;
//! panels and the rest of the window read it (tests/architecture.rs checks the panels). The
//! data set and its recording are one value, so a recording can never be another data set's.

use std::sync::Arc;

use handeye::detect::{Declared, Mode};
use handeye::input::{InputFile, TruthInput};
use handeye::pose;
use handeye::recording::Recording;

use super::Input;
use super::worker::DataSet;

/// The inputs, the declarations and the paired data set.
pub struct Loaded {
    hand: Input,
    eye: Input,
    truth: Option<TruthInput>,
    declared: (Declared, Mode),
    data: Option<DataSet>,
}

impl Loaded {
    /// Inputs not yet paired, nothing declared.
    pub fn new(hand: Input, eye: Input, truth: Option<TruthInput>) -> Loaded {
        Loaded {
            hand,
            eye,
            truth,
            declared: Default::default(),
            data: None,
        }
    }

    /// The hand stream's input.
    pub fn hand(&self) -> &Input {
        &self.hand
    }

    /// The eye stream's input.
    pub fn eye(&self) -> &Input {
        &self.eye
    }

    /// The ground truth, if one is open.
    pub fn truth(&self) -> Option<&TruthInput> {
        self.truth.as_ref()
    }

    /// What the user declared about the conventions, and whether the rest is detected (new
    /// files) or taken as declared (a convention chosen in the window, a session).
    pub fn declared(&self) -> (Declared, Mode) {
        self.declared
    }

    /// The paired data set, once there is one.
    pub fn data(&self) -> Option<&DataSet> {
        self.data.as_ref()
    }

    /// The recording the data set was made from.
    pub fn recording(&self) -> Option<&Arc<Recording>> {
        self.data.as_ref().and_then(|d| d.recording.as_ref())
    }

    /// The files of the inputs, as a result records them: hand, eye and the truth if any.
    pub fn records(&self) -> Vec<InputFile> {
        let mut inputs = vec![self.hand.record.clone(), self.eye.record.clone()];
        inputs.extend(self.truth.as_ref().map(|t| t.record.clone()));
        inputs
    }

    /// Replaces one stream's input; the data set stays until pairing replaces it (a followed
    /// recording keeps its rows on screen meanwhile).
    pub fn set_stream(&mut self, role: pose::Role, input: Input) {
        match role {
            pose::Role::Hand => self.hand = input,
            pose::Role::Eye => self.eye = input,
        }
    }

    /// Replaces (or removes) the ground truth.
    pub fn set_truth(&mut self, truth: Option<TruthInput>) {
        self.truth = truth;
    }

    /// Records what was declared about the inputs' conventions.
    pub fn declare(&mut self, declared: (Declared, Mode)) {
        self.declared = declared;
    }

    /// Installs the data set pairing made.
    pub fn set_data(&mut self, data: DataSet) {
        self.data = Some(data);
    }

    /// Forgets the data set: the inputs changed, or their pairing failed.
    pub fn clear_data(&mut self) {
        self.data = None;
    }
}
