//! Helpers of the live-view tests: the `radiosity view` process, a minimal
//! HTTP/1.1 client over `TcpStream`, and the binary frame's header.

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Runs `radiosity ARGS` and checks that it succeeds.
pub fn run_ok(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_radiosity"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "radiosity {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A running `radiosity view`, killed when dropped.
pub struct View {
    pub child: Child,
    /// `127.0.0.1:PORT`.
    pub address: String,
    /// Its folder (the save action writes under `out/` there).
    pub dir: tempfile::TempDir,
}

impl View {
    /// Starts `radiosity view ARGS --port 0` and reads the URL it prints.
    pub fn start(args: &[&str]) -> View {
        let dir = tempfile::tempdir().unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_radiosity"))
            .arg("view")
            .args(args)
            .args(["--port", "0", "--quiet"])
            .current_dir(dir.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let mut lines = BufReader::new(stdout).lines();
        let line = lines
            .next()
            .expect("view prints its URL")
            .expect("readable stdout");
        let address = line
            .split("http://")
            .nth(1)
            .and_then(|s| s.split('/').next())
            .unwrap_or_else(|| panic!("no URL in `{line}`"))
            .to_string();
        // Keep draining stdout so that the server never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        View {
            child,
            address,
            dir,
        }
    }

    /// GET `path`: the status and body.
    pub fn get(&self, path: &str) -> (u16, Vec<u8>) {
        request(&self.address, "GET", path, None)
    }

    /// POST `body` to `path`: the status and body.
    pub fn post(&self, path: &str, body: &str) -> (u16, Vec<u8>) {
        request(&self.address, "POST", path, Some(body))
    }

    /// GET `path` as JSON.
    pub fn json(&self, path: &str) -> serde_json::Value {
        let (status, body) = self.get(path);
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
        serde_json::from_slice(&body).unwrap()
    }

    /// POST a control action; its answer as JSON.
    pub fn control(&self, action: &str) -> serde_json::Value {
        let (status, body) = self.post("/api/control", &format!(r#"{{"action": "{action}"}}"#));
        assert_eq!(status, 200, "{}", String::from_utf8_lossy(&body));
        serde_json::from_slice(&body).unwrap()
    }

    /// Polls `/api/state` until `f` holds (at most 60 s); returns that state.
    pub fn wait_state(
        &self,
        what: &str,
        f: impl Fn(&serde_json::Value) -> bool,
    ) -> serde_json::Value {
        let t = Instant::now();
        loop {
            let s = self.json("/api/state");
            if f(&s) {
                return s;
            }
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "timed out waiting for {what}: {s}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for View {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// One HTTP/1.1 request with `Connection: close`; the status and body
/// (chunked bodies are not expected: every answer but the event stream has
/// a length).
pub fn request(address: &str, method: &str, path: &str, body: Option<&str>) -> (u16, Vec<u8>) {
    let mut s = TcpStream::connect(address).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(60))).unwrap();
    let body = body.unwrap_or("");
    write!(
        s,
        "{method} {path} HTTP/1.1\r\nHost: {address}\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    // Read the head, then Content-Length bytes (some servers keep the
    // connection open despite `Connection: close`), or to the end.
    let mut reader = BufReader::new(s);
    let mut head = String::new();
    loop {
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        if line == "\r\n" || line.is_empty() {
            break;
        }
        head += &line;
    }
    let status = head
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .expect("a status");
    let length = head.lines().find_map(|l| {
        let (name, value) = l.split_once(':')?;
        name.eq_ignore_ascii_case("content-length")
            .then(|| value.trim().parse::<usize>().ok())?
    });
    let mut body = Vec::new();
    match length {
        Some(n) => {
            body.resize(n, 0);
            reader.read_exact(&mut body).unwrap();
        }
        None => {
            reader.read_to_end(&mut body).unwrap();
        }
    }
    (status, body)
}

/// An open event stream: reads `state` events as they come.
pub struct Events {
    reader: BufReader<TcpStream>,
}

impl Events {
    /// Opens `/api/events`.
    pub fn open(address: &str) -> Events {
        let mut s = TcpStream::connect(address).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
        write!(
            s,
            "GET /api/events HTTP/1.1\r\nHost: {address}\r\nAccept: text/event-stream\r\n\r\n"
        )
        .unwrap();
        let mut reader = BufReader::new(s);
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        assert!(line.contains("200"), "{line}");
        Events { reader }
    }

    /// The next `state` event's data.
    pub fn next_state(&mut self) -> serde_json::Value {
        let mut line = String::new();
        loop {
            line.clear();
            assert!(
                self.reader.read_line(&mut line).unwrap() > 0,
                "stream ended"
            );
            // Chunked framing lines and keep-alives are skipped; data lines are whole.
            if let Some(data) = line.trim_end().strip_prefix("data: ") {
                if let Ok(v) = serde_json::from_str(data) {
                    return v;
                }
            }
        }
    }
}

/// A frame's header: (frame number, vertices, line vertices); checks the
/// magic, the version and that the length matches.
pub fn frame_header(bytes: &[u8]) -> (u32, usize, usize) {
    assert_eq!(&bytes[..4], b"RADF");
    let u = |i: usize| u32::from_le_bytes(bytes[4 + 4 * i..8 + 4 * i].try_into().unwrap());
    assert_eq!(u(0), 1, "version");
    let (number, v, l) = (u(1), u(2) as usize, u(3) as usize);
    assert_eq!(
        bytes.len(),
        20 + 4 * (6 * v + 3 * l),
        "length matches the counts"
    );
    (number, v, l)
}
