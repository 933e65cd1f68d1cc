//! The rows of the newest calculation request and what they belong to. A request starts them
//! (`begin`): afresh for other data, or keeping the rows of the same recording on screen, marked
//! as recomputing, until the new ones replace them. Only answers to the newest request are taken
//! in (`take`). Everything else reads them, so no panel can put a row of one request beside
//! another's, and what Export writes (`HandeyeApp::current`) is always one request's.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::time::Instant;

use handeye::Config;
use handeye::pipeline::{Calibration, Prepared};
use handeye::select::Method;

use super::worker::{DataSet, Response};

/// A row of Table 1: the calibration, or why it failed.
pub type Row = Result<Box<Calibration>, String>;

/// The results of the newest request.
#[derive(Default)]
pub struct Results {
    id: u64,
    /// The data set and parameters of the newest request: what an export of its rows records.
    request: Option<(DataSet, Config)>,
    /// Rows of the current data set; a row of an older request stays on screen (marked as
    /// recomputing) until the newest one replaces it.
    rows: BTreeMap<Method, Row>,
    /// The methods whose row came from the newest request.
    fresh: BTreeSet<Method>,
    candidates: Option<(Arc<Prepared>, f64)>,
    /// Requests the candidates and the vq row came from: old rows stay on screen until new
    /// ones replace them.
    candidates_id: u64,
    /// The request each row came from, for redrawing the sphere when the chosen one changes.
    row_ids: BTreeMap<Method, u64>,
    /// How many motions the candidates' θt keeps, counted once when they arrive.
    preselected: Option<usize>,
    /// Bootstrap resamples done of the total, while it runs.
    bootstrap_progress: Option<(usize, usize)>,
    /// Why the bootstrap failed.
    bootstrap_error: Option<String>,
    started: Option<Instant>,
    done: bool,
}

impl Results {
    /// Starts the rows of request `id` for `data` with `config`. Rows of other data (another
    /// recording, not a grown one) never stay on screen beside these.
    pub fn begin(&mut self, id: u64, data: &DataSet, config: &Config) {
        if self
            .request
            .as_ref()
            .is_none_or(|(d, _)| d.lineage != data.lineage)
        {
            *self = Results::default();
        }
        self.id = id;
        self.request = Some((data.clone(), config.clone()));
        self.fresh.clear();
        self.done = false;
        self.bootstrap_progress = None;
        self.bootstrap_error = None;
        self.started = Some(Instant::now());
    }

    /// Takes in a worker's answer when it answers the newest request (older ones are dropped).
    /// Returns the message of a calculation that panicked, for the window to show.
    pub fn take(&mut self, response: Response) -> Option<String> {
        match response {
            Response::Motions {
                id,
                prepared,
                theta_t,
                preselected,
            } if id == self.id => {
                self.preselected = Some(preselected);
                self.candidates = Some((prepared, theta_t));
                self.candidates_id = id;
            }
            Response::Row { id, method, result } if id == self.id => {
                self.row_ids.insert(method, id);
                self.rows.insert(method, result);
                self.fresh.insert(method);
            }
            Response::Done { id, .. } if id == self.id => self.done = true,
            Response::Bootstrap {
                id,
                method,
                done,
                total,
                result,
            } if id == self.id => match result {
                None => self.bootstrap_progress = Some((done, total)),
                Some(result) => {
                    self.bootstrap_progress = None;
                    match result {
                        Ok(judged) => {
                            if let Some(Ok(row)) = self.rows.get_mut(&method) {
                                row.uncertainty = Some(judged.uncertainty);
                                if judged.verdict.is_some() {
                                    row.verdict = judged.verdict;
                                }
                            }
                        }
                        Err(e) => self.bootstrap_error = Some(e),
                    }
                }
            },
            Response::Crashed { message } => {
                self.done = true;
                return Some(message);
            }
            _ => {}
        }
        None
    }

    /// The newest request's id.
    #[cfg(test)]
    pub fn id(&self) -> u64 {
        self.id
    }

    /// The data set and parameters of the newest request.
    pub fn request(&self) -> &Option<(DataSet, Config)> {
        &self.request
    }

    /// The rows on screen: the newest request's, and older ones of the same recording until
    /// they are replaced.
    pub fn rows(&self) -> &BTreeMap<Method, Row> {
        &self.rows
    }

    /// The methods whose row came from the newest request.
    pub fn fresh(&self) -> &BTreeSet<Method> {
        &self.fresh
    }

    /// The candidate motions drawn on the sphere, with the θt they were pre-selected by.
    pub fn candidates(&self) -> &Option<(Arc<Prepared>, f64)> {
        &self.candidates
    }

    /// The request the candidates came from.
    pub fn candidates_id(&self) -> u64 {
        self.candidates_id
    }

    /// The request each row came from.
    pub fn row_ids(&self) -> &BTreeMap<Method, u64> {
        &self.row_ids
    }

    /// How many motions θt keeps.
    pub fn preselected(&self) -> Option<usize> {
        self.preselected
    }

    /// Bootstrap resamples done of the total, while it runs.
    pub fn bootstrap_progress(&self) -> Option<(usize, usize)> {
        self.bootstrap_progress
    }

    /// Why the bootstrap failed.
    pub fn bootstrap_error(&self) -> &Option<String> {
        &self.bootstrap_error
    }

    /// When the newest request was sent.
    pub fn started(&self) -> Option<Instant> {
        self.started
    }

    /// Whether every row of the newest request is in.
    pub fn done(&self) -> bool {
        self.done
    }
}
