//! Batch snapshots (`solve --snapshot-every N --snapshots DIR`): each
//! snapshot's per-surface JSON and image are those of a plain solve stopped
//! at the same iteration, for an iterative, a progressive and the
//! hierarchical method.

use std::path::Path;
use std::process::Command;

fn solve(args: &[&str], extra: &[&str]) {
    let mut all = vec!["solve"];
    all.extend(args.iter().chain(extra).copied());
    all.extend(["--size", "40x30", "--aa", "1", "--quiet"]);
    super::support::run_ok(&all);
}

fn surfaces(path: &Path) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    v["surfaces"].clone()
}

#[test]
fn snapshots_equal_plain_solves_stopped_at_the_same_iteration() {
    for method in [
        &["cornell", "--method", "gauss-seidel", "--max-edge", "150"][..],
        &["cornell", "--method", "progressive", "--max-edge", "150"][..],
        &["cornell", "--method", "hierarchical"][..],
    ] {
        let dir = tempfile::tempdir().unwrap();
        let snaps = dir.path().join("snaps");
        let snaps_arg = snaps.to_str().unwrap();
        solve(
            method,
            &[
                "--max-iterations",
                "6",
                "--snapshot-every",
                "2",
                "--snapshots",
                snaps_arg,
            ],
        );
        let mut names: Vec<String> = std::fs::read_dir(&snaps)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        let expected: Vec<String> = [0, 2, 4, 6]
            .iter()
            .flat_map(|k| [format!("step_{k:06}.json"), format!("step_{k:06}.png")])
            .collect();
        assert_eq!(names, expected, "{method:?}");
        for k in ["2", "4"] {
            let json = dir.path().join(format!("plain{k}.json"));
            let png = dir.path().join(format!("plain{k}.png"));
            solve(
                method,
                &[
                    "--max-iterations",
                    k,
                    "--json",
                    json.to_str().unwrap(),
                    "--image",
                    png.to_str().unwrap(),
                ],
            );
            let snap = snaps.join(format!("step_{:06}", k.parse::<usize>().unwrap()));
            let record: serde_json::Value =
                serde_json::from_slice(&std::fs::read(snap.with_extension("json")).unwrap())
                    .unwrap();
            assert_eq!(
                record["step"]["iteration"].as_u64(),
                Some(k.parse().unwrap())
            );
            // Exactly equal: the same arithmetic up to step k, printed exactly.
            assert_eq!(
                record["surfaces"],
                surfaces(&json),
                "{method:?} at step {k}"
            );
            assert_eq!(
                std::fs::read(snap.with_extension("png")).unwrap(),
                std::fs::read(&png).unwrap(),
                "{method:?}: the image at step {k}"
            );
        }
    }
}

#[test]
fn snapshots_need_a_camera_and_a_positive_interval() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("s");
    let run = |scene: &str, every: &str| {
        Command::new(env!("CARGO_BIN_EXE_radiosity"))
            .args([
                "solve",
                scene,
                "--max-edge",
                "150",
                "--snapshot-every",
                every,
            ])
            .args(["--snapshots", d.to_str().unwrap(), "--quiet"])
            .output()
            .unwrap()
    };
    let out = run("cornell", "0");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--snapshot-every 0"));
    // An OBJ without a camera comment: a floor under a light.
    let obj = dir.path().join("lamp.obj");
    std::fs::write(
        dir.path().join("lamp.mtl"),
        "newmtl floor\nKd 0.5 0.5 0.5\nnewmtl light\nKd 0 0 0\nKe 10 10 10\n",
    )
    .unwrap();
    std::fs::write(
        &obj,
        "mtllib lamp.mtl\nv 0 0 0\nv 1000 0 0\nv 1000 0 1000\nv 0 0 1000\n\
         v 400 500 400\nv 600 500 400\nv 600 500 600\nv 400 500 600\n\
         usemtl floor\nf 1 4 3 2\nusemtl light\nf 5 6 7 8\n",
    )
    .unwrap();
    let out = run(obj.to_str().unwrap(), "1");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("no camera"), "{err}");
    assert!(!d.exists(), "nothing is written on refusal");
}
