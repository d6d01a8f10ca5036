//! A live solve: the state the solving thread and the viewer's server share.
//!
//! The solver calls [`Live`]'s [`Watch::step`] after every step. There it
//! records the step, publishes a [`Frame`] (at most every
//! [`LiveOptions::frame_interval`], and at every step while paused or
//! stepping), answers the viewer's link queries from the live state, and
//! blocks while the user has paused it. The server reads frames and history
//! and changes the [`Mode`]; it never touches the solver's data.

use crate::geometry::Polygon;
use crate::geometry::intersect::ray_polygon;
use crate::math::{Real, Rgb, Vec3};
use crate::solution::Solution;
use crate::solve::{ClusterBox, Control, IterationRecord, LinkView, SolveView, TreeElement, Watch};
use serde::Serialize;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// What the user asked the solver to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Solve freely.
    Running,
    /// Hold at the next step.
    Paused,
    /// Make one more step, then hold.
    Step,
    /// End the solve at the next step.
    Stopping,
}

/// Where the solve is.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "lowercase", tag = "state", content = "message")]
pub enum Status {
    /// Setting up (meshing, linking, form factors): no step yet.
    Starting,
    /// Steps are being made.
    Running,
    /// Held by the user: the solver waits at a step.
    Paused,
    /// The solver returned (converged, capped or stopped).
    Done,
    /// The solver failed; the message says why.
    Failed(String),
}

/// One published state of the solve.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Frame number, from 1, increasing.
    pub number: u64,
    /// The step it shows.
    pub record: IterationRecord,
    /// The leaves with their radiosity.
    pub solution: Solution,
    /// Unshot radiosity per leaf (progressive refinement).
    pub unshot: Option<Vec<Rgb>>,
    /// The whole element tree (the hierarchy).
    pub tree: Option<Vec<TreeElement>>,
    /// The tree's deepest level.
    pub max_level: Option<u32>,
}

/// What the viewer learns about a clicked point.
#[derive(Clone, Debug, Serialize)]
pub struct Pick {
    /// The leaf hit (index into the frame's solution).
    pub leaf: usize,
    /// Its polygon's vertices.
    pub polygon: Vec<[f32; 3]>,
    /// Its radiance L = B/π.
    pub radiance: [f32; 3],
    /// The links it gathers through, largest gathered power first.
    pub links: Vec<PickedLink>,
    /// Whether the method keeps links (false for progressive refinement
    /// and a saved file: `links` is then empty).
    pub links_known: bool,
}

/// One link of a [`Pick`].
#[derive(Clone, Debug, Serialize)]
pub struct PickedLink {
    /// The source polygon's vertices.
    pub source: Vec<[f32; 3]>,
    /// F·V.
    pub transport: f32,
    /// F·V·B_s per channel, W·m⁻².
    pub gathered: [f32; 3],
}

/// Why a pick has no answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PickError {
    /// The ray hits no element.
    #[error("the ray hits no element")]
    Miss,
    /// The solver did not reach a step in time (setting up, or a long step).
    #[error("the solver is busy (setting up or in a long step); click again in a moment")]
    Busy,
}

/// Pacing of a live solve.
#[derive(Clone, Copy, Debug)]
pub struct LiveOptions {
    /// The shortest time between two frames while running.
    pub frame_interval: Duration,
    /// A pause after every step (slow motion for watching; 0: none).
    pub step_delay: Duration,
    /// Start paused, before the first step.
    pub start_paused: bool,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            frame_interval: Duration::from_millis(100),
            step_delay: Duration::ZERO,
            start_paused: false,
        }
    }
}

/// A pending link query: the leaf, and where the answer goes.
struct LinkQuery {
    origin: Vec3,
    dir: Vec3,
    /// Once answered: the leaf hit with its links (None: the ray hits nothing).
    answer: Option<Option<Answer>>,
    id: u64,
}

/// A leaf under a ray and its links, from one view of the solve.
struct Answer {
    leaf: usize,
    polygon: Polygon,
    radiosity: Rgb,
    links: Vec<LinkView>,
    links_known: bool,
}

/// The most links a pick returns (the largest carriers): a matrix method's
/// row holds one per element.
pub const MAX_PICKED_LINKS: usize = 2000;

struct Inner {
    mode: Mode,
    status: Status,
    history: Vec<IterationRecord>,
    frame: Option<Arc<Frame>>,
    last_frame: Option<Instant>,
    queries: Vec<LinkQuery>,
    next_query: u64,
    resident: Option<Box<dyn SolveView + Send>>,
    clusters: Option<Arc<Vec<ClusterBox>>>,
    version: u64,
}

/// The shared state of one live solve.
pub struct Live {
    inner: Mutex<Inner>,
    /// Signalled when the mode changes or a query arrives (the solver waits
    /// on it while paused) and when a query is answered.
    wake: Condvar,
    options: LiveOptions,
    notify: tokio::sync::watch::Sender<u64>,
}

/// A summary of the state, the `/api/state` answer.
#[derive(Clone, Debug, Serialize)]
pub struct StateSummary {
    /// Where the solve is.
    pub status: Status,
    /// What the user asked.
    pub mode: Mode,
    /// The latest frame's number (0: none yet).
    pub frame: u64,
    /// Steps recorded.
    pub steps: usize,
    /// The latest step.
    pub last: Option<IterationRecord>,
    /// Leaves in the latest frame.
    pub leaves: usize,
    /// Whether frames carry unshot radiosity.
    pub has_unshot: bool,
    /// The deepest level in the latest frame's tree (None: no tree).
    pub max_level: Option<u32>,
    /// Clusters in the cluster tree (0: not clustered).
    pub clusters: usize,
}

impl Live {
    /// A live solve, paced by `options`.
    pub fn new(options: LiveOptions) -> Arc<Live> {
        let (notify, _) = tokio::sync::watch::channel(0);
        Arc::new(Live {
            inner: Mutex::new(Inner {
                mode: if options.start_paused {
                    Mode::Paused
                } else {
                    Mode::Running
                },
                status: Status::Starting,
                history: Vec::new(),
                frame: None,
                last_frame: None,
                queries: Vec::new(),
                next_query: 0,
                resident: None,
                clusters: None,
                version: 0,
            }),
            wake: Condvar::new(),
            options,
            notify,
        })
    }

    fn lock(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Wakes watchers of the state (the event stream) after a change.
    fn changed(&self, inner: &mut Inner) {
        inner.version += 1;
        self.notify.send_replace(inner.version);
    }

    /// A receiver told the state's version each time it changes.
    pub fn subscribe(&self) -> tokio::sync::watch::Receiver<u64> {
        self.notify.subscribe()
    }

    /// The state's summary.
    pub fn summary(&self) -> StateSummary {
        let inner = self.lock();
        let frame = inner.frame.as_deref();
        StateSummary {
            status: inner.status.clone(),
            mode: inner.mode,
            frame: frame.map_or(0, |f| f.number),
            steps: inner.history.len(),
            last: inner.history.last().cloned(),
            leaves: frame.map_or(0, |f| f.solution.elements.len()),
            has_unshot: frame.is_some_and(|f| f.unshot.is_some()),
            max_level: frame.and_then(|f| f.max_level),
            clusters: inner.clusters.as_ref().map_or(0, |c| c.len()),
        }
    }

    /// The history from step index `from` on.
    pub fn history(&self, from: usize) -> Vec<IterationRecord> {
        let inner = self.lock();
        inner.history.get(from..).unwrap_or(&[]).to_vec()
    }

    /// The latest frame.
    pub fn frame(&self) -> Option<Arc<Frame>> {
        self.lock().frame.clone()
    }

    /// The cluster tree's boxes, once a clustered hierarchy has shown them.
    pub fn clusters(&self) -> Option<Arc<Vec<ClusterBox>>> {
        self.lock().clusters.clone()
    }

    /// Sets the mode (pause, resume, step, stop). A finished solve ignores it.
    pub fn set_mode(&self, mode: Mode) {
        let mut inner = self.lock();
        if matches!(inner.status, Status::Done | Status::Failed(_)) {
            return;
        }
        inner.mode = mode;
        // Paused once the solver holds (it says so, at its next step);
        // running as soon as it is let go.
        if inner.status == Status::Paused && mode != Mode::Paused {
            inner.status = Status::Running;
        }
        self.changed(&mut inner);
        self.wake.notify_all();
    }

    /// The solve is over, and `last` its final step: the final frame is
    /// made from `resident`, the finished state, which stays queryable
    /// (pending queries are answered from it).
    pub fn finish(&self, last: IterationRecord, resident: Box<dyn SolveView + Send>) {
        let mut inner = self.lock();
        let number = inner.frame.as_ref().map_or(1, |f| f.number + 1);
        inner.frame = Some(Arc::new(Self::make_frame(number, &last, resident.as_ref())));
        inner.status = Status::Done;
        inner.resident = Some(resident);
        Self::answer_queries(&mut inner, None);
        self.changed(&mut inner);
        self.wake.notify_all();
    }

    /// The solve failed with `message`.
    pub fn fail(&self, message: String) {
        let mut inner = self.lock();
        inner.status = Status::Failed(message);
        Self::answer_queries(&mut inner, None);
        self.changed(&mut inner);
        self.wake.notify_all();
    }

    /// Answers every pending query from `view`, else from the resident
    /// state, else with nothing known.
    fn answer_queries(inner: &mut Inner, view: Option<&dyn SolveView>) {
        let resident = inner.resident.as_deref().map(|r| r as &dyn SolveView);
        let Some(source) = view.or(resident) else {
            return;
        };
        if inner.queries.iter().all(|q| q.answer.is_some()) {
            return;
        }
        // The leaf is found in the same state whose links are read: the
        // published frame may be older than a refinement.
        let solution = source.solution();
        for q in inner.queries.iter_mut().filter(|q| q.answer.is_none()) {
            q.answer = Some(
                nearest_hit(&solution, q.origin, q.dir).map(|(leaf, polygon)| {
                    let mut links = source.links(leaf);
                    links.sort_by(|a, b| b.gathered.sum().total_cmp(&a.gathered.sum()));
                    links.truncate(MAX_PICKED_LINKS);
                    Answer {
                        leaf,
                        polygon,
                        radiosity: solution.elements[leaf].radiosity,
                        links,
                        links_known: source.has_links(),
                    }
                }),
            );
        }
    }

    /// The leaf under a ray from `origin` along `dir`, with its links (the
    /// [`MAX_PICKED_LINKS`] that carry most, largest first): asked of the
    /// solver at its next step (at once while it is paused) or of the
    /// finished solve's state. Waits at most `timeout` for the solver.
    pub fn pick(&self, origin: Vec3, dir: Vec3, timeout: Duration) -> Result<Pick, PickError> {
        let mut inner = self.lock();
        let id = inner.next_query;
        inner.next_query += 1;
        inner.queries.push(LinkQuery {
            origin,
            dir,
            answer: None,
            id,
        });
        Self::answer_queries(&mut inner, None);
        self.wake.notify_all();
        let deadline = Instant::now() + timeout;
        let answer = loop {
            if let Some(i) = inner
                .queries
                .iter()
                .position(|q| q.id == id && q.answer.is_some())
            {
                break inner.queries.swap_remove(i).answer.flatten();
            }
            let now = Instant::now();
            if now >= deadline {
                inner.queries.retain(|q| q.id != id);
                return Err(PickError::Busy);
            }
            inner = self
                .wake
                .wait_timeout(inner, deadline - now)
                .unwrap_or_else(|e| e.into_inner())
                .0;
        };
        let a = answer.ok_or(PickError::Miss)?;
        Ok(Pick {
            leaf: a.leaf,
            polygon: vertices(&a.polygon),
            radiance: rgb32(a.radiosity * (1.0 / std::f64::consts::PI)),
            links: a
                .links
                .iter()
                .map(|l| PickedLink {
                    source: vertices(&l.source),
                    transport: l.transport as f32,
                    gathered: rgb32(l.gathered),
                })
                .collect(),
            links_known: a.links_known,
        })
    }

    /// Makes a frame of `view` at `record`.
    fn make_frame(number: u64, record: &IterationRecord, view: &dyn SolveView) -> Frame {
        let tree = view.tree();
        Frame {
            number,
            record: *record,
            solution: view.solution(),
            unshot: view.unshot(),
            max_level: tree
                .as_ref()
                .map(|t| t.iter().map(|e| e.level).max().unwrap_or(0)),
            tree,
        }
    }
}

fn vertices(p: &Polygon) -> Vec<[f32; 3]> {
    p.vertices()
        .iter()
        .map(|v| [v.x as f32, v.y as f32, v.z as f32])
        .collect()
}

fn rgb32(c: Rgb) -> [f32; 3] {
    c.0.map(|v| v as f32)
}

/// The nearest leaf a ray hits, by a scan over the leaves (one query per click).
fn nearest_hit(solution: &Solution, origin: Vec3, dir: Vec3) -> Option<(usize, Polygon)> {
    let mut best: Option<(Real, usize)> = None;
    for (i, e) in solution.elements.iter().enumerate() {
        let t_max = best.map_or(Real::INFINITY, |b| b.0);
        if let Some((hit, _)) = ray_polygon(origin, dir, &e.polygon, 0.0, t_max) {
            best = Some((hit.t, i));
        }
    }
    best.map(|(_, i)| (i, solution.elements[i].polygon))
}

impl Watch for Live {
    fn step(&self, record: &IterationRecord, view: &dyn SolveView) -> Control {
        let mut inner = self.lock();
        inner.history.push(*record);
        if inner.status == Status::Starting {
            inner.status = Status::Running;
        }
        // The cluster tree is built once, before the first step.
        if inner.clusters.is_none() {
            inner.clusters = view.clusters().map(Arc::new);
        }
        let due = inner
            .last_frame
            .is_none_or(|t| t.elapsed() >= self.options.frame_interval);
        if due || inner.mode != Mode::Running {
            // Build outside the lock: the server keeps answering meanwhile.
            let number = inner.frame.as_ref().map_or(1, |f| f.number + 1);
            drop(inner);
            let frame = Arc::new(Self::make_frame(number, record, view));
            inner = self.lock();
            inner.frame = Some(frame);
            inner.last_frame = Some(Instant::now());
        }
        Self::answer_queries(&mut inner, Some(view));
        self.changed(&mut inner);
        self.wake.notify_all();
        if inner.mode == Mode::Step {
            inner.mode = Mode::Paused;
        }
        while inner.mode == Mode::Paused {
            // Held (again, should a resume and a pause have come in between).
            if inner.status != Status::Paused {
                inner.status = Status::Paused;
                self.changed(&mut inner);
            }
            inner = self
                .wake
                .wait_timeout(inner, Duration::from_millis(200))
                .unwrap_or_else(|e| e.into_inner())
                .0;
            Self::answer_queries(&mut inner, Some(view));
            self.wake.notify_all();
        }
        if inner.mode == Mode::Stopping {
            return Control::Stop;
        }
        let delay = self.options.step_delay;
        drop(inner);
        if !delay.is_zero() {
            std::thread::sleep(delay);
        }
        Control::Continue
    }
}
