//! `radiosity view`: solve a scene while a page on localhost shows it live
//! (and lets the user pause, step, stop and save), or show a saved PLY.

use super::solve::{Outcome, SolveArgs, snapshot_writer, solve_with, write_record};
use anyhow::{Context, bail};
use clap::Args;
use radiosity::geometry::{Aabb, Polygon};
use radiosity::live::server::{self, SaveFn};
use radiosity::live::{AppState, CameraInfo, Content, Live, LiveOptions, Mode, SceneInfo};
use radiosity::math::{PI, Real, Rgb};
use radiosity::mesh::{self, Mesh, SaveOptions};
use radiosity::scene::Scene;
use radiosity::solution::{Solution, SolvedElement};
use radiosity::solve::{Control, IterationRecord, SolveView, SolvedVector, Watch};
use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Options of `radiosity view`: those of `solve` (whose outputs, `--json`,
/// `--save`, `--image` and `--plot`, are written when the solve ends), and
/// the server's.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// The solve to watch; SCENE may also be a saved `.ply`, shown without solving.
    #[command(flatten)]
    pub solve: SolveArgs,
    /// The port to serve on (0: any free port; the URL is printed).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// The address to bind. Only localhost by default: another address
    /// exposes the controls (and the save action) to the network.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: IpAddr,
    /// Start paused, before the first step (press step or resume).
    #[arg(long)]
    pub paused: bool,
    /// Wait this many milliseconds after every step, to watch a fast solve.
    #[arg(long, value_name = "MS", default_value_t = 0)]
    pub step_delay_ms: u64,
    /// The shortest time between two frames while running, in milliseconds.
    #[arg(long, value_name = "MS", default_value_t = 100)]
    pub frame_ms: u64,
}

/// Two watches in turn: the viewer and the batch snapshots.
struct Both<'a>(&'a dyn Watch, &'a dyn Watch);

impl Watch for Both<'_> {
    fn step(&self, record: &IterationRecord, view: &dyn SolveView) -> Control {
        let a = self.0.step(record, view);
        let b = self.1.step(record, view);
        if a == Control::Stop || b == Control::Stop {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

/// Where "save" writes: `--save` and `--json`, or `out/view.ply` and `out/view.json`.
fn save_paths(args: &SolveArgs) -> (PathBuf, PathBuf) {
    (
        args.outputs
            .save
            .clone()
            .unwrap_or_else(|| PathBuf::from("out/view.ply")),
        args.json
            .clone()
            .unwrap_or_else(|| PathBuf::from("out/view.json")),
    )
}

/// A box as the page reads it (the unit cube for an empty one).
fn bounds_of(b: Aabb) -> [[f32; 3]; 2] {
    if b.is_empty() {
        return [[0.0; 3], [1.0; 3]];
    }
    [b.min, b.max].map(|v| v.to_array().map(|x| x as f32))
}

/// Runs `radiosity view`.
pub fn run(args: ViewArgs) -> anyhow::Result<()> {
    let live = Live::new(LiveOptions {
        frame_interval: Duration::from_millis(args.frame_ms),
        step_delay: Duration::from_millis(args.step_delay_ms),
        start_paused: args.paused,
    });
    let is_ply = Path::new(&args.solve.scene.scene)
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ply"));
    let (state, solver) = if is_ply {
        (saved_file(&args, &live)?, None)
    } else {
        let (state, solver) = start_solve(args.solve, live.clone())?;
        (state, Some(solver))
    };
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .context("starting the server's runtime")?;
    let served = runtime.block_on(async move {
        let address = SocketAddr::new(args.host, args.port);
        let listener = tokio::net::TcpListener::bind(address)
            .await
            .with_context(|| {
                format!("cannot listen on {address}: pick another --port (0 takes any free one)")
            })?;
        let local = listener.local_addr()?;
        println!("radiosity view: http://{local}/ (Ctrl-C to stop)");
        let shutdown_live = live.clone();
        let shutdown = async move {
            let _ = tokio::signal::ctrl_c().await;
            println!("stopping: the solve ends at its next step, the server now");
            shutdown_live.set_mode(Mode::Stopping);
        };
        server::serve(listener, state, shutdown)
            .await
            .context("serving the viewer")
    });
    // A save waiting for the solve does not hold the exit up.
    runtime.shutdown_timeout(Duration::from_secs(1));
    // The solve stops at its next step and writes what `solve` would.
    if let Some(solver) = solver {
        let deadline = Instant::now() + SOLVER_EXIT_WAIT;
        while !solver.is_finished() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(20));
        }
        if !solver.is_finished() {
            eprintln!(
                "warning: the solve did not stop within {} s; its outputs are not written",
                SOLVER_EXIT_WAIT.as_secs()
            );
        }
    }
    served
}

/// How long Ctrl-C waits for the solve to reach its next step and end.
const SOLVER_EXIT_WAIT: Duration = Duration::from_secs(10);

/// A saved mesh: its triangles as the solution (flat radiance their
/// vertices' mean), finished at once.
fn saved_file(args: &ViewArgs, live: &Arc<Live>) -> anyhow::Result<AppState> {
    if args.solve.snapshot_every.is_some() {
        bail!("--snapshot-every needs a solve; a saved .ply is only shown");
    }
    let path = PathBuf::from(&args.solve.scene.scene);
    let file = mesh::ply::read(&path)?;
    let mesh: Mesh = file.mesh;
    if mesh.triangles.is_empty() {
        bail!("{}: the file has no faces to show", path.display());
    }
    let elements = mesh
        .triangles
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let [a, b, c] = t.map(|k| mesh.positions[k as usize]);
            let mean = t
                .iter()
                .fold(Rgb::ZERO, |s, &k| s + mesh.radiance[k as usize])
                * (1.0 / 3.0);
            SolvedElement {
                polygon: Polygon::triangle(a, b, c),
                patch: mesh.triangle_patch.get(i).copied().unwrap_or(0),
                radiosity: mean * PI,
            }
        })
        .collect();
    live.finish(
        IterationRecord {
            residual: Real::NAN,
            ..IterationRecord::default()
        },
        Box::new(SolvedVector {
            solution: Solution { elements },
            ..SolvedVector::default()
        }),
    );
    let info = SceneInfo {
        name: path.display().to_string(),
        method: "saved".into(),
        camera: file.camera.as_ref().map(CameraInfo::of),
        bounds: bounds_of(Aabb::from_points(&mesh.positions)),
    };
    Ok(AppState {
        live: live.clone(),
        info: Arc::new(info),
        content: Content::Saved(Arc::new(mesh)),
        save: None,
    })
}

/// What the solving thread leaves for "save".
#[derive(Default)]
struct Finished {
    outcome: Option<Outcome>,
    failed: Option<String>,
}

/// Starts the solve on its own thread, watched by `live`.
fn start_solve(
    args: SolveArgs,
    live: Arc<Live>,
) -> anyhow::Result<(AppState, std::thread::JoinHandle<()>)> {
    let scene = Arc::new(args.scene.load()?);
    // Check the snapshot options before serving anything.
    drop(snapshot_writer(&scene, &args)?);
    let info = SceneInfo {
        name: scene.name.clone(),
        method: args.method.name().to_string(),
        camera: scene.camera.as_ref().map(CameraInfo::of),
        bounds: bounds_of(scene.bbox()),
    };
    let (ply, json) = save_paths(&args);
    let finished = Arc::new(Mutex::new(Finished::default()));
    let args = Arc::new(args);
    let solver = {
        let (scene, live, finished, args) =
            (scene.clone(), live.clone(), finished.clone(), args.clone());
        std::thread::Builder::new()
            .name("solve".into())
            .spawn(move || solve_thread(&scene, &args, &live, &finished))
            .context("starting the solving thread")?
    };
    let save: Arc<SaveFn> = {
        let (scene, live, finished) = (scene.clone(), live.clone(), finished.clone());
        Arc::new(move || save_when_done(&scene, &live, &finished, &ply, &json))
    };
    let state = AppState {
        live,
        info: Arc::new(info),
        content: Content::Solve(scene),
        save: Some(save),
    };
    Ok((state, solver))
}

fn solve_thread(scene: &Scene, args: &SolveArgs, live: &Arc<Live>, finished: &Mutex<Finished>) {
    let snapshots = match snapshot_writer(scene, args) {
        Ok(w) => w,
        Err(e) => {
            live.fail(format!("{e:#}"));
            return;
        }
    };
    let watch: &dyn Watch = live.as_ref();
    let both = snapshots.as_ref().map(|w| Both(watch, w));
    let watch = both.as_ref().map_or(watch, |b| b as &dyn Watch);
    // A panic in the solver is reported to the page, not left as a solve
    // that never ends.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        solve_with(scene, args, Some(watch))
    }))
    .unwrap_or_else(|panic| {
        let what = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_default();
        Err(anyhow::anyhow!("the solver panicked: {what}"))
    });
    let snapshot_result = snapshots.map(|w| w.finish());
    let mut done = finished.lock().unwrap_or_else(|e| e.into_inner());
    match result {
        Ok(mut outcome) => {
            if let Some(Err(e)) = snapshot_result {
                eprintln!("warning: {e}");
            }
            let st = &outcome.report.stats;
            println!(
                "solve done: {} iterations, {}, {} leaves, {:.3} s",
                st.iterations,
                if outcome.report.converged {
                    "converged"
                } else {
                    "not converged"
                },
                st.leaves,
                st.seconds.total
            );
            let last = outcome.report.history.last().copied().unwrap_or_default();
            let resident = outcome.resident.take().unwrap_or_else(|| {
                Box::new(SolvedVector {
                    solution: outcome.solution.clone(),
                    ..SolvedVector::default()
                })
            });
            live.finish(last, resident);
            // Then what `solve` would write, where asked: the record, mesh,
            // image and plot (a gathered image may take a while).
            if let Err(e) = write_outputs(scene, args, &outcome) {
                eprintln!("warning: {e:#}");
            }
            done.outcome = Some(outcome);
        }
        Err(e) => {
            let message = format!("{e:#}");
            eprintln!("error: {message}");
            live.fail(message.clone());
            done.failed = Some(message);
        }
    }
}

/// The files `solve` writes at its end, where the options ask for them.
fn write_outputs(scene: &Scene, args: &SolveArgs, outcome: &Outcome) -> anyhow::Result<()> {
    if let Some(path) = &args.json {
        write_record(scene, outcome, path)?;
        println!("wrote {}", path.display());
    }
    super::solve_outputs::write(
        scene,
        &outcome.method,
        &outcome.solution,
        &outcome.report,
        &args.outputs,
    )
}

/// "Stop and save": stops a running solve, waits for it to return (at most
/// a minute), and writes its mesh and run record.
fn save_when_done(
    scene: &Scene,
    live: &Live,
    finished: &Mutex<Finished>,
    ply: &Path,
    json: &Path,
) -> Result<String, String> {
    live.set_mode(Mode::Stopping);
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        {
            let done = finished.lock().unwrap_or_else(|e| e.into_inner());
            if let Some(message) = &done.failed {
                return Err(format!("the solve failed, nothing to save: {message}"));
            }
            if let Some(outcome) = &done.outcome {
                let opts = SaveOptions {
                    solve_seconds: Some(outcome.report.stats.seconds.total),
                    ..SaveOptions::default()
                };
                mesh::save_solution_ply(scene, &outcome.solution, ply, &opts)
                    .map_err(|e| format!("{e:#}"))?;
                write_record(scene, outcome, json).map_err(|e| format!("{e:#}"))?;
                let saved = format!("{} and {}", ply.display(), json.display());
                println!("saved {saved}");
                return Ok(saved);
            }
        }
        if Instant::now() >= deadline {
            return Err("the solve has not stopped within a minute; try again".into());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}
