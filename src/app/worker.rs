//! The app's one background worker: every calibration the window shows is computed here, off
//! the UI thread. A newer request supersedes an older one; relative motions are cached per data
//! set so that moving θt or the codebook size costs only selection and solving.

use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};

use handeye::Config;
use handeye::motion::Side;
use handeye::pipeline::{self, Calibration, Prepared, SweepPoint};
use handeye::pose::Frames;
use handeye::select::{Method, Metric};
use handeye::uncertainty::Uncertainty;
use nalgebra::Isometry3;
use rayon::prelude::*;

/// A data set the worker computes on; `id` changes whenever the data change.
#[derive(Clone)]
pub struct DataSet {
    pub id: u64,
    pub frames: Arc<Frames>,
    pub truth: Option<Isometry3<f64>>,
    /// The recording the frames came from, for the verdict (none in tests that make frames
    /// directly).
    pub recording: Option<Arc<handeye::recording::Recording>>,
    /// The files the frames were read from, as a result records them.
    pub inputs: Arc<Vec<handeye::input::InputFile>>,
    /// The same for the successive data sets of one followed recording: their rows stay on
    /// screen (as recomputing) until the newer data's come in.
    pub lineage: u64,
}

/// The bootstrap's intervals with the verdict they make.
#[derive(Debug)]
pub struct Judged {
    pub uncertainty: Uncertainty,
    pub verdict: Option<handeye::verdict::Verdict>,
}

/// What the UI asks for.
pub enum Request {
    /// Table 1 rows for the current parameters, `config.select` first.
    Calibrate {
        id: u64,
        data: DataSet,
        config: Config,
    },
    /// The codebook sweep (Fig. 3/4).
    Sweep {
        id: u64,
        data: DataSet,
        config: Config,
        sizes: Vec<usize>,
    },
    /// A bug, on purpose: the tests' way to check that a panic in the worker is survived.
    #[cfg(test)]
    Crash,
}

/// What the worker answers; every answer carries the id of its request.
pub enum Response {
    /// The candidate motions of the current parameters, for the sphere.
    Motions {
        id: u64,
        prepared: Arc<Prepared>,
        theta_t: f64,
        /// How many pass pre-selection: counted here, not over millions of motions on the UI
        /// thread.
        preselected: usize,
    },
    /// One method's row (or why it failed).
    Row {
        id: u64,
        method: Method,
        result: Result<Box<Calibration>, String>,
    },
    /// All rows of the request are in.
    Done { id: u64 },
    /// Bootstrap progress for the chosen method and, at the end, its result.
    Bootstrap {
        id: u64,
        method: Method,
        done: usize,
        total: usize,
        /// The intervals and the chosen row's verdict judged again with them (boxed: the
        /// other answers are small).
        result: Option<Result<Box<Judged>, String>>,
    },
    /// Sweep progress with the points so far, and at the end all of them.
    Sweep {
        id: u64,
        total: usize,
        points: Vec<SweepPoint>,
        finished: bool,
    },
    /// The computation panicked (a bug); the worker has restarted with an empty cache.
    Crashed { message: String },
}

/// Sets up the threads every calculation of the window runs on (rayon's global pool): one per
/// core, at a lower priority, so that the window's threads take a core whenever they draw.
/// Called once, before the window opens; the command line runs at normal priority.
pub fn configure_threads() {
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    // One core fewer left the second core idle between frames once they were paced: with both,
    // opening a 1,500-frame recording showed its first row after 0.75 s instead of 1.25 s on
    // 2 cores and a software adapter, for frame intervals as before (docs/PERFORMANCE.md).
    // Already built (a second window in one process): the first set-up stands.
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(cores)
        .thread_name(|k| format!("handeye-calc-{k}"))
        .start_handler(|_| lower_priority())
        .build_global();
}

/// Makes a calculation thread of the window yield to the window's own.
pub fn configure_priority() {
    lower_priority();
}

/// Makes the calling thread yield to the window's threads.
fn lower_priority() {
    #[cfg(unix)]
    // SAFETY: setpriority with PRIO_PROCESS and who = 0 changes only the calling thread's nice
    // value on Linux; it touches no memory. Failure leaves the priority as it was.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, 10);
    }
}

/// The handle the UI keeps.
pub struct Worker {
    requests: Sender<Request>,
    pub responses: Receiver<Response>,
}

impl Worker {
    /// Starts the worker thread; `wake` is called after every response (to repaint the UI).
    pub fn start(wake: impl Fn() + Send + 'static) -> Worker {
        let (requests, inbox) = channel::<Request>();
        let (outbox, responses) = channel::<Response>();
        std::thread::Builder::new()
            .name("handeye-worker".into())
            .spawn(move || {
                // A bug in a calculation must not leave the window waiting forever: the panic
                // hook has written the autosave, the UI is told, and the worker starts afresh.
                lower_priority();
                loop {
                    let run = std::panic::AssertUnwindSafe(|| run(&inbox, &outbox, &wake));
                    match std::panic::catch_unwind(run) {
                        Ok(()) => return,
                        Err(payload) => {
                            let message = payload
                                .downcast_ref::<&str>()
                                .map(|s| s.to_string())
                                .or_else(|| payload.downcast_ref::<String>().cloned())
                                .unwrap_or_else(|| "a panic".into());
                            let _ = outbox.send(Response::Crashed { message });
                            wake();
                        }
                    }
                }
            })
            .ok();
        Worker {
            requests,
            responses,
        }
    }

    /// Queues a request; a later one replaces it if the worker has not started it yet.
    pub fn send(&self, request: Request) {
        let _ = self.requests.send(request);
    }
}

/// Motions cached for one data set and side.
struct Cache {
    key: (u64, Side),
    prepared: Arc<Prepared>,
}

fn run(inbox: &Receiver<Request>, outbox: &Sender<Response>, wake: &dyn Fn()) {
    let mut cache: Option<Cache> = None;
    let mut pending: Option<Request> = None;
    loop {
        let request = match pending.take() {
            Some(r) => r,
            None => match inbox.recv() {
                Ok(r) => r,
                Err(_) => return,
            },
        };
        let request = newest(inbox, request);
        let send = |response: Response| {
            let _ = outbox.send(response);
            wake();
        };
        match request {
            Request::Calibrate { id, data, config } => {
                // Parameters out of their limits or too many frames: every row says why
                // instead of computing forever.
                let ready = config
                    .checked()
                    .map_err(|e| e.to_string())
                    .and_then(|config| {
                        prepared(&mut cache, &data, config.axes).map(|p| (p, config))
                    });
                let (prepared, config) = match ready {
                    Ok(ready) => ready,
                    Err(e) => {
                        for method in Method::ALL {
                            let result = Err(e.clone());
                            send(Response::Row { id, method, result });
                        }
                        send(Response::Done { id });
                        continue;
                    }
                };
                let m = &prepared.motions;
                let preselected = (0..m.len())
                    .into_par_iter()
                    .with_min_len(16_384)
                    .filter(|&k| m.passes(k, config.theta_t()))
                    .count();
                // Shown with the first row, which follows within a frame's time or two: a frame
                // of its own would take the cores the row needs where frames are costly
                // (llvmpipe draws one in about 40 ms of both), and the progress tick shows it
                // where the chosen row is slow.
                let _ = outbox.send(Response::Motions {
                    id,
                    prepared: prepared.clone(),
                    theta_t: config.theta_t(),
                    preselected,
                });
                // The chosen method first, the slow exhaustive search last.
                let mut order = vec![config.select];
                let mut chosen = None;
                for method in [
                    Method::Vq,
                    Method::Temporal,
                    Method::All,
                    Method::Exhaustive,
                ] {
                    if !order.contains(&method) {
                        order.push(method);
                    }
                }
                // The rows other than temporal order share their candidates.
                pipeline::calibrate_methods(
                    &data.frames,
                    &prepared,
                    &config,
                    &order,
                    data.truth.as_ref(),
                    |method, result| {
                        let result = result
                            .map(|mut c| {
                                if let Some(recording) = &data.recording {
                                    c.verdict = Some(handeye::verdict::judge(recording, &c));
                                }
                                Box::new(c)
                            })
                            .map_err(|e| e.to_string());
                        // The bootstrap judges the chosen row again with its intervals.
                        if method == config.select && config.bootstrap > 0 {
                            chosen = result.as_ref().ok().cloned();
                        }
                        send(Response::Row { id, method, result });
                        pending = superseded(inbox);
                        pending.is_none()
                    },
                );
                if pending.is_none() {
                    send(Response::Done { id });
                }
                if let (None, Some(mut chosen), true) = (&pending, chosen, config.bootstrap > 0) {
                    let (method, total) = (config.select, config.bootstrap);
                    let x = chosen.x;
                    let result = pipeline::bootstrap(&data.frames, &config, &x, total, |done| {
                        send(Response::Bootstrap {
                            id,
                            method,
                            done,
                            total,
                            result: None,
                        });
                        pending = superseded(inbox);
                        pending.is_none()
                    });
                    let result = match result {
                        // The intervals are what the verdict judges determination by, once
                        // they are in.
                        Ok(Some(uncertainty)) => {
                            chosen.uncertainty = Some(uncertainty.clone());
                            let verdict = data
                                .recording
                                .as_ref()
                                .map(|r| handeye::verdict::judge(r, &chosen));
                            Some(Ok(Box::new(Judged {
                                uncertainty,
                                verdict,
                            })))
                        }
                        Ok(None) => None,
                        Err(e) => Some(Err(e.to_string())),
                    };
                    if result.is_some() {
                        send(Response::Bootstrap {
                            id,
                            method,
                            done: total,
                            total,
                            result,
                        });
                    }
                }
            }
            #[cfg(test)]
            Request::Crash => panic!("a bug on purpose"),
            Request::Sweep {
                id,
                data,
                config,
                sizes,
            } => {
                let metrics = sweep_order(config.metric);
                let total = sizes.len() * metrics.len();
                let ready = config.checked().ok().and_then(|config| {
                    Some((prepared(&mut cache, &data, config.axes).ok()?, config))
                });
                let Some((prepared, config)) = ready else {
                    send(Response::Sweep {
                        id,
                        total,
                        points: Vec::new(),
                        finished: true,
                    });
                    continue;
                };
                let swept = pipeline::sweep_prepared(
                    &data.frames,
                    &prepared,
                    &config,
                    &sizes,
                    &metrics,
                    data.truth.as_ref(),
                    |so_far| {
                        send(Response::Sweep {
                            id,
                            total,
                            points: so_far.to_vec(),
                            finished: false,
                        });
                        pending = superseded(inbox);
                        pending.is_none()
                    },
                );
                // A sweep that cannot run (too few motions) shows no points rather than none ever.
                let points = swept.unwrap_or_default();
                if pending.is_none() {
                    send(Response::Sweep {
                        id,
                        total,
                        points,
                        finished: true,
                    });
                }
            }
        }
    }
}

/// The metrics a sweep computes, the one in use first: its curve is the one the user is
/// tuning, and is complete halfway through.
pub(super) fn sweep_order(in_use: Metric) -> [Metric; 2] {
    match in_use {
        Metric::Hemisphere => [Metric::Hemisphere, Metric::Axial],
        Metric::Axial => [Metric::Axial, Metric::Hemisphere],
    }
}

/// The newest of the queued requests: the ones before it are already out of date. (The app runs
/// one worker for calibrations and another for sweeps, so they never supersede each other.)
fn newest(inbox: &Receiver<Request>, mut request: Request) -> Request {
    while let Ok(newer) = inbox.try_recv() {
        request = newer;
    }
    request
}

/// A request that arrived while computing, if any.
fn superseded(inbox: &Receiver<Request>) -> Option<Request> {
    match inbox.try_recv() {
        Ok(r) => Some(newest(inbox, r)),
        Err(TryRecvError::Empty | TryRecvError::Disconnected) => None,
    }
}

fn prepared(
    cache: &mut Option<Cache>,
    data: &DataSet,
    side: Side,
) -> Result<Arc<Prepared>, String> {
    let key = (data.id, side);
    if let Some(c) = cache.as_ref().filter(|c| c.key == key) {
        return Ok(c.prepared.clone());
    }
    let prepared = Arc::new(Prepared::new(&data.frames, side).map_err(|e| e.to_string())?);
    *cache = Some(Cache {
        key,
        prepared: prepared.clone(),
    });
    Ok(prepared)
}

#[cfg(test)]
mod tests {
    use std::sync::Mutex;

    use super::*;

    fn data() -> DataSet {
        let synthetic = handeye::synth::synthesize(&handeye::synth::SynthConfig {
            frames: 40,
            ..handeye::synth::SynthConfig::default()
        });
        DataSet {
            id: 1,
            frames: Arc::new(synthetic.frames),
            truth: None,
            recording: None,
            inputs: Arc::new(Vec::new()),
            lineage: 1,
        }
    }

    fn calibrate(id: u64, codebook: usize) -> Request {
        Request::Calibrate {
            id,
            data: data(),
            config: Config {
                codebook,
                ..Config::default()
            },
        }
    }

    /// The ids of the rows and of the ends of the responses.
    fn rows_and_ends(responses: &Receiver<Response>) -> (Vec<u64>, Vec<u64>) {
        let (mut rows, mut ends) = (Vec::new(), Vec::new());
        for response in responses.try_iter() {
            match response {
                Response::Row { id, .. } => rows.push(id),
                Response::Done { id } => ends.push(id),
                _ => {}
            }
        }
        (rows, ends)
    }

    #[test]
    fn of_requests_queued_before_the_worker_looks_only_the_newest_is_computed() {
        let (requests, inbox) = channel();
        let (outbox, responses) = channel();
        for (id, codebook) in [(1, 40), (2, 60), (3, 80)] {
            requests.send(calibrate(id, codebook)).unwrap();
        }
        // With the sender gone, the worker returns once its inbox is empty.
        drop(requests);
        run(&inbox, &outbox, &|| {});
        let (rows, ends) = rows_and_ends(&responses);
        assert_eq!(rows, vec![3; Method::ALL.len()]);
        assert_eq!(ends, vec![3]);
    }

    #[test]
    fn a_request_arriving_mid_table_ends_the_older_one_after_its_row() {
        let (requests, inbox) = channel();
        let (outbox, responses) = channel::<Response>();
        requests.send(calibrate(1, 40)).unwrap();
        // `wake` follows every response, as the window does: after the first row of the first
        // request a newer one arrives; once that is done, the sender goes and the worker
        // returns.
        let sender = Mutex::new(Some(requests));
        let (rows, ends) = (Mutex::new(Vec::new()), Mutex::new(Vec::new()));
        let wake = || {
            for response in responses.try_iter() {
                let mut sender = sender.lock().unwrap();
                match response {
                    Response::Row { id, .. } => {
                        rows.lock().unwrap().push(id);
                        if id == 1
                            && rows.lock().unwrap().len() == 1
                            && let Some(s) = sender.as_ref()
                        {
                            s.send(calibrate(2, 60)).unwrap();
                        }
                    }
                    Response::Done { id } => {
                        ends.lock().unwrap().push(id);
                        if id == 2 {
                            sender.take();
                        }
                    }
                    _ => {}
                }
            }
        };
        run(&inbox, &outbox, &wake);
        let rows = rows.into_inner().unwrap();
        assert_eq!(rows.iter().filter(|&&id| id == 1).count(), 1, "{rows:?}");
        assert_eq!(
            rows.iter().filter(|&&id| id == 2).count(),
            Method::ALL.len(),
            "{rows:?}"
        );
        // The superseded request never says it is done.
        assert_eq!(ends.into_inner().unwrap(), vec![2]);
    }
}
