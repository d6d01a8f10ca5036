//! The watch hook: a watch that stops the solve at step k leaves what a solve
//! capped at k iterations returns, for every method; the live session holds
//! a solve while paused, makes exactly one step per "step", and answers link
//! queries from the solver's own state.

use radiosity::classic::{self, ClassicConfig, DenseMethod};
use radiosity::hierarchy::{self, HierarchyConfig};
use radiosity::live::{Live, LiveOptions, Mode, PickError, Status};
use radiosity::math::Vec3;
use radiosity::scene::{Scene, presets};
use radiosity::solution::Solution;
use radiosity::solve::{Control, IterationRecord, ProgressiveOptions, RunHooks, SolveView, Watch};
use std::sync::Mutex;
use std::time::Duration;

/// Stops at step `k`, keeping the solution it saw there.
struct StopAt {
    k: usize,
    seen: Mutex<Option<Solution>>,
}

impl Watch for StopAt {
    fn step(&self, record: &IterationRecord, view: &dyn SolveView) -> Control {
        if record.iteration >= self.k {
            *self.seen.lock().unwrap() = Some(view.solution());
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

fn coarse_cornell() -> (Scene, Option<f64>) {
    // A coarse mesh: the test is about the hook, not the light.
    (presets::cornell(), Some(150.0))
}

fn classic_config(method: DenseMethod, max_iterations: usize) -> ClassicConfig {
    let (_, max_edge) = coarse_cornell();
    let mut c = ClassicConfig {
        max_edge,
        method,
        ..ClassicConfig::default()
    };
    c.stop.max_iterations = max_iterations;
    c.stop.tolerance = 0.0;
    c
}

#[test]
fn stopping_at_step_k_equals_a_solve_capped_at_k_for_every_classical_method() {
    let (scene, _) = coarse_cornell();
    for method in [
        DenseMethod::Jacobi,
        DenseMethod::GaussSeidel,
        DenseMethod::Sor { omega: 1.2 },
        DenseMethod::Progressive(ProgressiveOptions::default()),
    ] {
        let k = 3;
        let capped = classic::run(&scene, &classic_config(method, k)).unwrap();
        let watch = StopAt {
            k,
            seen: Mutex::new(None),
        };
        let stopped = classic::run_with(
            &scene,
            &classic_config(method, 1000),
            RunHooks {
                watch: Some(&watch),
                ..RunHooks::default()
            },
        )
        .unwrap();
        assert_eq!(stopped.solution, capped.solution, "{method:?}");
        assert_eq!(stopped.report.stats.iterations, k as u64, "{method:?}");
        assert!(!stopped.report.converged);
        // What the watch saw at step k is the state returned.
        assert_eq!(watch.seen.lock().unwrap().as_ref(), Some(&capped.solution));
        assert!(
            stopped.matrix.is_some() != matches!(method, DenseMethod::Progressive(_)),
            "the matrix is kept for a watched matrix method only"
        );
    }
}

#[test]
fn stopping_the_hierarchy_at_step_k_equals_a_solve_capped_at_k() {
    let scene = presets::cornell();
    let mut config = HierarchyConfig::default();
    let k = 4;
    config.stop.max_iterations = k;
    let capped = hierarchy::run(&scene, &config).unwrap();
    config.stop.max_iterations = 1000;
    let watch = StopAt {
        k,
        seen: Mutex::new(None),
    };
    let stopped = hierarchy::run_with(
        &scene,
        &config,
        RunHooks {
            watch: Some(&watch),
            ..RunHooks::default()
        },
    )
    .unwrap();
    assert_eq!(stopped.solution, capped.solution);
    assert_eq!(watch.seen.lock().unwrap().as_ref(), Some(&capped.solution));
}

/// Waits until `f` holds (at most 30 s, polling).
fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t = std::time::Instant::now();
    while !f() {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "timed out waiting: {what}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn a_paused_live_solve_holds_steps_once_per_step_and_answers_link_queries() {
    let scene = presets::cornell();
    let live = Live::new(LiveOptions {
        start_paused: true,
        ..LiveOptions::default()
    });
    let config = HierarchyConfig::default();
    let solver = {
        let live = live.clone();
        let scene = scene.clone();
        std::thread::spawn(move || {
            let run = hierarchy::run_with(
                &scene,
                &config,
                RunHooks {
                    watch: Some(live.as_ref()),
                    ..RunHooks::default()
                },
            )
            .unwrap();
            live.finish(
                *run.report.history.last().unwrap(),
                Box::new(hierarchy::SolvedHierarchy::new(run.hierarchy.clone())),
            );
            run
        })
    };
    // Held at the first record (iteration 0), which is published as frame 1.
    wait_for("the hold at step 0", || {
        live.summary().status == Status::Paused
    });
    let held_from = std::time::Instant::now();
    let s = live.summary();
    assert_eq!((s.steps, s.frame), (1, 1));
    // While held, a click is answered from the solver's state: the floor
    // below the camera gathers from the light among others.
    let camera = scene.camera.unwrap();
    let pick = live
        .pick(
            camera.eye,
            (camera.look_at - camera.eye).normalize(),
            Duration::from_secs(10),
        )
        .expect("the camera's centre ray hits the box");
    assert!(pick.links_known && !pick.links.is_empty());
    // Held for over a second in all before the next step.
    std::thread::sleep(Duration::from_millis(1200).saturating_sub(held_from.elapsed()));
    // One step, then held again.
    live.set_mode(Mode::Step);
    wait_for("one step, then the hold", || {
        let s = live.summary();
        s.steps == 2 && s.status == Status::Paused
    });
    std::thread::sleep(Duration::from_millis(300));
    assert_eq!(live.summary().steps, 2);
    // The 1.2 s held is not counted in the history's seconds: between the
    // two records lies one sweep.
    let history = live.history(0);
    assert!(
        history[1].seconds - history[0].seconds < 1.0,
        "{history:?} counts the 1.2 s held"
    );
    live.set_mode(Mode::Running);
    let run = solver.join().unwrap();
    assert_eq!(live.summary().status, Status::Done);
    assert_eq!(live.history(0).len(), run.report.history.len());
    // After the solve, queries are answered from the finished hierarchy.
    let after = live
        .pick(
            camera.eye,
            (camera.look_at - camera.eye).normalize(),
            Duration::from_secs(1),
        )
        .unwrap();
    assert!(after.links_known);
    let nothing = live.pick(camera.eye, -Vec3::Z, Duration::from_secs(1));
    assert_eq!(
        nothing.err(),
        Some(PickError::Miss),
        "a ray out of the open front hits nothing"
    );
}
