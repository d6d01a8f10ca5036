//! `radiosity view`'s endpoints, tested over HTTP against the real binary:
//! state, history, frames, the controls, malformed messages, two clients at
//! once, saving, Ctrl-C, and a saved file shown without solving.

use super::support::{Events, View, frame_header, request};
use std::time::Duration;

fn error_of(body: &[u8]) -> String {
    let v: serde_json::Value = serde_json::from_slice(body).unwrap();
    v["error"].as_str().unwrap().to_string()
}

#[test]
fn a_paused_progressive_view_steps_answers_bad_requests_and_saves() {
    let view = View::start(&[
        "cornell",
        "--method",
        "progressive",
        "--max-edge",
        "100",
        "--paused",
    ]);
    // Held at step 0 once the solver reaches it.
    let s = view.wait_state("the first step", |s| {
        s["steps"] == 1 && s["status"]["state"] == "paused"
    });
    assert_eq!(s["frame"], 1);
    assert_eq!(s["has_unshot"], true);

    let scene = view.json("/api/scene");
    assert_eq!(scene["name"], "cornell");
    assert_eq!(scene["method"], "progressive");
    assert!(scene["camera"]["eye"].is_array());

    // Frames: flat and unshot carry every leaf as triangles and outlines;
    // a progressive solve has no hierarchy levels.
    let (status, flat) = view.get("/api/frame?mode=flat");
    assert_eq!(status, 200);
    let (number, v, l) = frame_header(&flat);
    let leaves = s["leaves"].as_u64().unwrap() as usize;
    assert_eq!(number, 1);
    assert!(
        v >= 3 * leaves && l >= 2 * 3 * leaves,
        "{v} {l} for {leaves} leaves"
    );
    let (status, unshot) = view.get("/api/frame?mode=unshot");
    assert_eq!(status, 200);
    assert_eq!(frame_header(&unshot).1, v);
    let (status, smooth) = view.get("/api/frame?mode=smooth");
    assert_eq!(status, 200);
    frame_header(&smooth);
    let (status, body) = view.get("/api/frame?mode=level&level=1");
    assert_eq!(status, 409);
    assert!(error_of(&body).contains("hierarch"));
    let (status, body) = view.get("/api/clusters");
    assert_eq!(status, 409);
    assert!(error_of(&body).contains("--clustering on"));
    let (status, body) = view.get("/api/frame?mode=sideways");
    assert_eq!(status, 400);
    assert!(error_of(&body).contains("smooth, flat, unshot or level"));
    let (status, body) = view.get("/api/frame?level=minus");
    assert_eq!(status, 400, "{}", String::from_utf8_lossy(&body));

    // Malformed and unknown messages get a 4xx that says what to send; the
    // solve is untouched.
    let (status, body) = view.post("/api/control", "{not json");
    assert_eq!(status, 400);
    assert!(error_of(&body).contains(r#""action""#));
    let (status, body) = view.post("/api/control", r#"{"action": "dance"}"#);
    assert_eq!(status, 400);
    assert!(error_of(&body).contains("dance"));
    let (status, _) = view.post("/api/pick", r#"{"origin": [0, 0]}"#);
    assert_eq!(status, 400);
    let (status, _) = view.post(
        "/api/pick",
        r#"{"origin": [0, 0, 0], "direction": [0, 0, 0]}"#,
    );
    assert_eq!(status, 400);
    let (status, body) = view.get("/no/such/page");
    assert_eq!(status, 404);
    assert!(error_of(&body).contains("/api/"));
    let (status, _) = view.get("/api/history?from=-1");
    assert_eq!(status, 400);
    assert_eq!(view.json("/api/state")["steps"], 1, "still held at step 0");

    // Two clients at once: both streams get the initial state, then both
    // see the step a third client asks for.
    let mut a = Events::open(&view.address);
    let mut b = Events::open(&view.address);
    assert_eq!(a.next_state()["steps"], 1);
    assert_eq!(b.next_state()["steps"], 1);
    view.control("step");
    let after = |e: &mut Events| loop {
        let s = e.next_state();
        if s["steps"] == 2 && s["status"]["state"] == "paused" {
            return s;
        }
    };
    after(&mut a);
    after(&mut b);
    std::thread::sleep(Duration::from_millis(300));
    let s = view.json("/api/state");
    assert_eq!(s["steps"], 2, "one step, then held: {s}");
    let history = view.json("/api/history?from=0");
    assert_eq!(history.as_array().unwrap().len(), 2);
    assert_eq!(history[1]["iteration"], 1);
    assert_eq!(
        view.json("/api/history?from=1").as_array().unwrap().len(),
        1
    );

    // A link query on a progressive solve: the leaf, no links (it keeps none).
    let camera = &scene["camera"];
    let dir: Vec<f64> = (0..3)
        .map(|k| camera["look_at"][k].as_f64().unwrap() - camera["eye"][k].as_f64().unwrap())
        .collect();
    let pick = format!(
        r#"{{"origin": {}, "direction": [{}, {}, {}]}}"#,
        camera["eye"], dir[0], dir[1], dir[2]
    );
    let (status, body) = view.post("/api/pick", &pick);
    assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
    let p: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(p["links_known"], false);

    // Closing a stream neither stops nor hurts the server.
    drop(a);
    drop(b);
    view.control("resume");
    view.control("save");
    let s = view.wait_state("the end", |s| s["status"]["state"] == "done");
    let out = view.dir.path().join("out");
    let record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("view.json")).unwrap()).unwrap();
    assert_eq!(record["method"], "progressive");
    assert_eq!(
        record["history"].as_array().unwrap().len(),
        s["steps"].as_u64().unwrap() as usize,
        "the record holds every step the viewer saw"
    );
    assert!(std::fs::metadata(out.join("view.ply")).unwrap().len() > 0);
    // Controls after the end change nothing.
    assert_eq!(view.control("pause")["status"]["state"], "done");
}

#[test]
fn ctrl_c_shuts_the_viewer_down_cleanly_mid_solve() {
    let mut view = View::start(&[
        "cornell",
        "--method",
        "progressive",
        "--step-delay-ms",
        "50",
    ]);
    view.wait_state("a few steps", |s| s["steps"].as_u64().unwrap_or(0) >= 3);
    let _stream = Events::open(&view.address);
    let pid = view.child.id().to_string();
    let kill = std::process::Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap();
    assert!(kill.success());
    let t = std::time::Instant::now();
    let status = loop {
        if let Some(status) = view.child.try_wait().unwrap() {
            break status;
        }
        assert!(
            t.elapsed() < Duration::from_secs(10),
            "still running after Ctrl-C"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(status.success(), "{status:?}");
    assert!(std::net::TcpStream::connect(&view.address).is_err());
}

#[test]
fn a_saved_ply_is_shown_without_solving() {
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("box.ply");
    super::support::run_ok(&[
        "solve",
        "cornell",
        "--method",
        "jacobi",
        "--max-edge",
        "150",
        "--quiet",
        "--save",
        ply.to_str().unwrap(),
    ]);
    let view = View::start(&[ply.to_str().unwrap()]);
    let s = view.wait_state("the file", |s| s["frame"] == 1);
    assert_eq!(s["status"]["state"], "done");
    assert_eq!(view.json("/api/scene")["method"], "saved");
    let (status, smooth) = view.get("/api/frame?mode=smooth");
    assert_eq!(status, 200);
    let (_, v, _) = frame_header(&smooth);
    let (status, flat) = view.get("/api/frame?mode=flat");
    assert_eq!(status, 200);
    assert_eq!(frame_header(&flat).1, v, "one triangle per face either way");
    let (status, body) = request(
        &view.address,
        "POST",
        "/api/control",
        Some(r#"{"action": "save"}"#),
    );
    assert_eq!(status, 409);
    assert!(error_of(&body).contains("saved file"));
    let (status, _) = view.get("/api/frame?mode=level");
    assert_eq!(status, 409);
}

#[test]
fn a_hierarchical_view_shows_levels_clusters_and_the_links_of_a_leaf() {
    let view = View::start(&["cornell", "--method", "hierarchical", "--json", "h.json"]);
    let s = view.wait_state("the end", |s| s["status"]["state"] == "done");
    // The outputs `solve` would write are written when the solve ends.
    let path = view.dir.path().join("h.json");
    let t = std::time::Instant::now();
    while !path.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "no {}",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let record: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!(record["method"], "hierarchical");
    let max_level = s["max_level"].as_u64().expect("a hierarchy has levels");
    assert!(max_level >= 3, "{s}");
    // Level 0 is the input patches themselves: one polygon each.
    let (status, level0) = view.get("/api/frame?mode=level&level=0");
    assert_eq!(status, 200);
    let (_, v0, _) = frame_header(&level0);
    let (_, deepest, _) = frame_header(
        &view
            .get(&format!("/api/frame?mode=level&level={max_level}"))
            .1,
    );
    let (_, flat, _) = frame_header(&view.get("/api/frame?mode=flat").1);
    assert!(v0 < deepest, "deeper levels have more elements");
    assert_eq!(deepest, flat, "the deepest level is the leaves");
    // The cluster tree: a root at depth 0 holding every patch's area.
    let clusters = view.json("/api/clusters");
    let clusters = clusters.as_array().unwrap();
    assert_eq!(clusters.len() as u64, s["clusters"].as_u64().unwrap());
    assert_eq!(clusters[0]["depth"], 0);
    assert!(
        clusters
            .iter()
            .skip(1)
            .all(|c| c["depth"].as_u64() > Some(0))
    );
    // A leaf of the back wall gathers from the light, among others.
    let (status, body) = view.post(
        "/api/pick",
        r#"{"origin": [278, 273, -800], "direction": [0, 0, 1]}"#,
    );
    assert_eq!(status, 200);
    let p: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(p["links_known"], true);
    let links = p["links"].as_array().unwrap();
    assert!(!links.is_empty());
    let carried = |l: &serde_json::Value| {
        (0..3)
            .map(|c| l["gathered"][c].as_f64().unwrap())
            .sum::<f64>()
    };
    assert!(
        links.windows(2).all(|w| carried(&w[0]) >= carried(&w[1])),
        "largest first"
    );
}
