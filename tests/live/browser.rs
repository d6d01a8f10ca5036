//! The page in a real browser: headless Chromium, driven over the DevTools
//! protocol (a WebSocket), loads `radiosity view`'s page and takes
//! screenshots. The scene is drawn (not one flat colour), the picture
//! changes while the solve runs, and it stops changing when paused.
//!
//! Chromium comes from Debian's `chromium` package (`.ci/run` installs it
//! when missing; `RADIOSITY_CHROMIUM` names another binary). Without one the
//! test fails under CI and is skipped, with a note, elsewhere. With
//! `RADIOSITY_SCREENSHOTS=DIR` the screenshots are kept in DIR, to look at.

use super::support::{View, request};
use base64::Engine;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

/// A headless Chromium with one page, killed when dropped.
struct Browser {
    child: Child,
    socket: WebSocket<MaybeTlsStream<TcpStream>>,
    next_id: u64,
    _profile: tempfile::TempDir,
}

fn find_chromium() -> Option<String> {
    if let Ok(p) = std::env::var("RADIOSITY_CHROMIUM") {
        return Some(p);
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::split_paths(&path)
                .map(|d| d.join(name))
                .find(|p| p.is_file())
                .map(|p| p.to_string_lossy().into_owned())
        })
}

impl Browser {
    /// Starts Chromium (software WebGL through SwiftShader) and attaches to its page.
    fn launch(binary: &str) -> Browser {
        let profile = tempfile::tempdir().unwrap();
        let mut child = Command::new(binary)
            .args([
                "--headless",
                "--no-sandbox",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-quic",
                "--remote-debugging-port=0",
                "--window-size=900,600",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {binary}: {e}"));
        // "DevTools listening on ws://127.0.0.1:PORT/devtools/browser/…"
        let stderr = child.stderr.take().unwrap();
        let mut lines = BufReader::new(stderr).lines();
        let port = loop {
            let line = lines
                .next()
                .expect("Chromium printed no DevTools address")
                .unwrap();
            if let Some(rest) = line.split("ws://127.0.0.1:").nth(1) {
                break rest.split('/').next().unwrap().to_string();
            }
        };
        std::thread::spawn(move || for _ in lines {});
        let address = format!("127.0.0.1:{port}");
        let t = Instant::now();
        let page = loop {
            let (_, body) = request(&address, "GET", "/json/list", None);
            let targets: Value = serde_json::from_slice(&body).unwrap_or(Value::Null);
            let page = targets.as_array().and_then(|ts| {
                ts.iter()
                    .find(|t| t["type"] == "page")
                    .and_then(|t| t["webSocketDebuggerUrl"].as_str().map(str::to_string))
            });
            if let Some(p) = page {
                break p;
            }
            assert!(t.elapsed() < Duration::from_secs(30), "no page target");
            std::thread::sleep(Duration::from_millis(100));
        };
        let (socket, _) = tungstenite::connect(page).expect("the page's DevTools socket");
        Browser {
            child,
            socket,
            next_id: 1,
            _profile: profile,
        }
    }

    /// Sends one DevTools command and waits for its result (events in
    /// between are skipped).
    fn call(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        let message = json!({ "id": id, "method": method, "params": params });
        self.socket
            .send(Message::Text(message.to_string().into()))
            .unwrap();
        loop {
            let Message::Text(text) = self.socket.read().unwrap() else {
                continue;
            };
            let v: Value = serde_json::from_str(&text).unwrap();
            if v["id"] == id {
                assert!(v["error"].is_null(), "{method}: {}", v["error"]);
                return v["result"].clone();
            }
        }
    }

    /// Evaluates `expression` in the page; its value.
    fn eval(&mut self, expression: &str) -> Value {
        let r = self.call(
            "Runtime.evaluate",
            json!({ "expression": expression, "returnByValue": true }),
        );
        r["result"]["value"].clone()
    }

    /// Polls `expression` until it is true (at most 60 s).
    fn wait(&mut self, what: &str, expression: &str) {
        let t = Instant::now();
        while self.eval(expression) != Value::Bool(true) {
            let state = self.eval("JSON.stringify(window.viewer)");
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "timed out: {what} ({state})"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// A screenshot of the 3D canvas, as RGB pixels.
    fn canvas(&mut self) -> image::RgbImage {
        let rect = self.eval(
            "(() => { const r = document.getElementById('gl').getBoundingClientRect(); \
             return [r.x, r.y, r.width, r.height]; })()",
        );
        let r: Vec<f64> = (0..4).map(|k| rect[k].as_f64().unwrap()).collect();
        let shot = self.call(
            "Page.captureScreenshot",
            json!({ "format": "png", "clip": { "x": r[0], "y": r[1], "width": r[2], "height": r[3], "scale": 1 } }),
        );
        let png = base64::engine::general_purpose::STANDARD
            .decode(shot["data"].as_str().unwrap())
            .unwrap();
        let image = image::load_from_memory(&png).unwrap().to_rgb8();
        if let Some(dir) = std::env::var_os("RADIOSITY_SCREENSHOTS") {
            let path = std::path::Path::new(&dir).join(format!("view_{}.png", self.next_id));
            image.save(&path).unwrap();
        }
        image
    }
}

impl Drop for Browser {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The number of pixels whose colour differs by more than 8 in a channel.
fn changed_pixels(a: &image::RgbImage, b: &image::RgbImage) -> usize {
    assert_eq!(a.dimensions(), b.dimensions());
    a.pixels()
        .zip(b.pixels())
        .filter(|(p, q)| (0..3).any(|c| p[c].abs_diff(q[c]) > 8))
        .count()
}

#[test]
fn the_page_draws_the_solve_live_and_holds_still_when_paused() {
    let Some(chromium) = find_chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "Chromium is missing: .ci/run installs it (apt-get install chromium)"
        );
        eprintln!(
            "note: no Chromium on this machine; the browser test is skipped (apt-get install chromium runs it)"
        );
        return;
    };
    // Progressive refinement, slowed down so that it runs for minutes.
    let view = View::start(&[
        "cornell",
        "--method",
        "progressive",
        "--step-delay-ms",
        "30",
    ]);
    let mut browser = Browser::launch(&chromium);
    browser.call("Page.enable", json!({}));
    browser.call(
        "Page.navigate",
        json!({ "url": format!("http://{}/", view.address) }),
    );
    browser.wait(
        "the first frame",
        "window.viewer && window.viewer.framesDrawn >= 1",
    );
    assert_eq!(browser.eval("window.viewer.error"), Value::Null);

    // Drawn: many colours, not one flat fill.
    let first = browser.canvas();
    let mut colours: Vec<[u8; 3]> = first.pixels().map(|p| p.0).collect();
    colours.sort_unstable();
    colours.dedup();
    assert!(
        colours.len() > 50,
        "only {} colours: nothing drawn",
        colours.len()
    );

    // Changing while the solve runs.
    let frame = browser.eval("window.viewer.frame").as_u64().unwrap();
    browser.wait(
        "five more frames",
        &format!("window.viewer.frame >= {}", frame + 5),
    );
    let later = browser.canvas();
    let changed = changed_pixels(&first, &later);
    let total = (first.width() * first.height()) as usize;
    assert!(
        changed > total / 100,
        "only {changed} of {total} pixels changed while solving"
    );

    // Paused: once the page has the last frame, the picture holds.
    view.control("pause");
    let paused = view.wait_state("paused", |s| s["status"]["state"] == "paused");
    let last = paused["frame"].as_u64().unwrap();
    browser.wait("the last frame", &format!("window.viewer.frame >= {last}"));
    std::thread::sleep(Duration::from_millis(300));
    let held = browser.canvas();
    std::thread::sleep(Duration::from_millis(1500));
    let still = browser.canvas();
    assert_eq!(
        changed_pixels(&held, &still),
        0,
        "the picture changed while paused"
    );
    assert_eq!(view.json("/api/state")["steps"], paused["steps"]);
}
