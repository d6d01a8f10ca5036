//! The viewer's HTTP server (axum): the page and its script, embedded in the
//! binary; the state, history and frames as JSON and binary; a stream of
//! state changes as server-sent events; and the controls.
//!
//! | route | answer |
//! |---|---|
//! | `GET /` , `GET /viewer.js` | the page and its script |
//! | `GET /api/scene` | name, method, camera and bounds ([`SceneInfo`]) |
//! | `GET /api/state` | where the solve is ([`StateSummary`](super::StateSummary)) |
//! | `GET /api/history?from=K` | the convergence history from step K on |
//! | `GET /api/frame?mode=smooth\|flat\|unshot\|level&level=N` | the latest frame, binary ([`frame`](super::frame)) |
//! | `GET /api/clusters` | the cluster tree's boxes with their depth (a clustered hierarchy) |
//! | `GET /api/events` | server-sent `state` events, one per change (at most 20 a second) |
//! | `POST /api/control` | `{"action": "pause"\|"resume"\|"step"\|"stop"\|"save"}` |
//! | `POST /api/pick` | `{"origin": [x,y,z], "direction": [x,y,z]}`: the leaf hit and its links |
//!
//! Bad requests get a 4xx with a JSON `{"error": …}` that says what to send
//! instead; the solve is never touched by one.

use super::frame::{self, DisplayMode};
use super::session::{Live, Mode, PickError};
use crate::math::Vec3;
use crate::mesh::Mesh;
use crate::scene::Scene;
use axum::Router;
use axum::body::Bytes;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Query, State};
use axum::http::{StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use serde::{Deserialize, Serialize};
use std::convert::Infallible;
use std::sync::Arc;
use std::time::Duration;
use tokio_stream::StreamExt;
use tokio_stream::wrappers::WatchStream;

const INDEX_HTML: &str = include_str!("assets/index.html");
const VIEWER_JS: &str = include_str!("assets/viewer.js");

/// How long a pick waits for a busy solver to reach its next step.
const PICK_TIMEOUT: Duration = Duration::from_secs(5);

/// The scene as the page sets up its camera.
#[derive(Clone, Debug, Serialize)]
pub struct SceneInfo {
    /// The scene's (or file's) name.
    pub name: String,
    /// The method solving it (`saved` for a file).
    pub method: String,
    /// The scene's camera: eye, look-at, up and vertical field of view in degrees.
    pub camera: Option<CameraInfo>,
    /// Bounds: the lowest and highest corner.
    pub bounds: [[f32; 3]; 2],
}

/// A camera, as [`SceneInfo`] carries it.
#[derive(Clone, Debug, Serialize)]
pub struct CameraInfo {
    /// The eye point.
    pub eye: [f32; 3],
    /// The point looked at.
    pub look_at: [f32; 3],
    /// The up direction.
    pub up: [f32; 3],
    /// The vertical field of view in degrees.
    pub fov_y_degrees: f32,
}

impl CameraInfo {
    /// The camera of a scene or file.
    pub fn of(c: &crate::scene::Camera) -> CameraInfo {
        CameraInfo {
            eye: f3(c.eye),
            look_at: f3(c.look_at),
            up: f3(c.up),
            fov_y_degrees: c.fov_y_degrees as f32,
        }
    }
}

fn f3(v: Vec3) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// Where smooth frames come from.
#[derive(Clone)]
pub enum Content {
    /// A solve of this scene: frames are the live solution, meshed on demand.
    Solve(Arc<Scene>),
    /// A saved mesh: smooth frames are its own vertex radiance.
    Saved(Arc<Mesh>),
}

/// What "save" does: writes the files and says which, or why not.
pub type SaveFn = dyn Fn() -> Result<String, String> + Send + Sync;

/// The server's shared state.
#[derive(Clone)]
pub struct AppState {
    /// The live solve (or a finished one holding a saved file's solution).
    pub live: Arc<Live>,
    /// The scene description for the page.
    pub info: Arc<SceneInfo>,
    /// The source of smooth frames.
    pub content: Content,
    /// The save action, when there is anything to save.
    pub save: Option<Arc<SaveFn>>,
}

/// The routes above over `state`.
pub fn router(state: AppState) -> Router {
    Router::new()
        .route("/", get(index))
        .route("/viewer.js", get(script))
        .route("/api/scene", get(scene))
        .route("/api/state", get(state_summary))
        .route("/api/history", get(history))
        .route("/api/frame", get(frame))
        .route("/api/clusters", get(clusters))
        .route("/api/events", get(events))
        .route("/api/control", post(control))
        .route("/api/pick", post(pick))
        .fallback(not_found)
        .with_state(state)
}

/// An error answer: the status and a JSON `{"error": message}`.
fn error(status: StatusCode, message: impl Into<String>) -> Response {
    #[derive(Serialize)]
    struct Body {
        error: String,
    }
    (
        status,
        axum::Json(Body {
            error: message.into(),
        }),
    )
        .into_response()
}

/// A query, or a 400 that names the rejection and shows the right form.
fn parse_query<T>(
    q: Result<Query<T>, QueryRejection>,
    what: &str,
    usage: &str,
) -> Result<T, Response> {
    q.map(|Query(q)| q).map_err(|e| {
        error(
            StatusCode::BAD_REQUEST,
            format!("bad {what} query ({e}): {usage}"),
        )
    })
}

/// A JSON body, or a 400 that names the parse error and shows the right form.
fn parse_body<T: serde::de::DeserializeOwned>(
    body: &[u8],
    what: &str,
    usage: &str,
) -> Result<T, Response> {
    serde_json::from_slice(body).map_err(|e| {
        error(
            StatusCode::BAD_REQUEST,
            format!("malformed {what} ({e}): {usage}"),
        )
    })
}

async fn not_found(uri: axum::http::Uri) -> Response {
    error(
        StatusCode::NOT_FOUND,
        format!(
            "no route {uri}: the page is at /, its data under /api/ (state, history, frame, events, control, pick)"
        ),
    )
}

async fn index() -> Response {
    (
        [(header::CONTENT_TYPE, "text/html; charset=utf-8")],
        INDEX_HTML,
    )
        .into_response()
}

async fn script() -> Response {
    (
        [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
        VIEWER_JS,
    )
        .into_response()
}

async fn scene(State(s): State<AppState>) -> Response {
    axum::Json(s.info.as_ref().clone()).into_response()
}

async fn state_summary(State(s): State<AppState>) -> Response {
    axum::Json(s.live.summary()).into_response()
}

#[derive(Deserialize)]
struct HistoryQuery {
    from: Option<usize>,
}

async fn history(
    State(s): State<AppState>,
    q: Result<Query<HistoryQuery>, QueryRejection>,
) -> Response {
    let q = match parse_query(
        q,
        "history",
        "use /api/history?from=K with K a step index ≥ 0",
    ) {
        Ok(q) => q,
        Err(e) => return e,
    };
    axum::Json(s.live.history(q.from.unwrap_or(0))).into_response()
}

#[derive(Deserialize)]
struct FrameQuery {
    mode: Option<String>,
    level: Option<u32>,
}

async fn frame(
    State(s): State<AppState>,
    q: Result<Query<FrameQuery>, QueryRejection>,
) -> Response {
    let usage = "use /api/frame?mode=smooth|flat|unshot|level&level=N";
    let q = match parse_query(q, "frame", usage) {
        Ok(q) => q,
        Err(e) => return e,
    };
    let mode = match DisplayMode::parse(q.mode.as_deref().unwrap_or("smooth"), q.level) {
        Ok(m) => m,
        Err(e) => return error(StatusCode::BAD_REQUEST, e),
    };
    let Some(latest) = s.live.frame() else {
        return error(
            StatusCode::SERVICE_UNAVAILABLE,
            "no frame yet: the solve is still setting up; wait for a state event with frame > 0",
        );
    };
    let content = s.content.clone();
    let encoded = tokio::task::spawn_blocking(move || match (&content, mode) {
        (Content::Saved(mesh), DisplayMode::Smooth) => Ok(frame::encode_mesh(mesh, latest.number)),
        (Content::Saved(_), DisplayMode::Flat) => frame::encode(None, &latest, DisplayMode::Flat),
        (Content::Saved(_), DisplayMode::Unshot) => Err(frame::FrameError::NoUnshot),
        (Content::Saved(_), _) => Err(frame::FrameError::NoTree),
        (Content::Solve(scene), mode) => frame::encode(Some(scene), &latest, mode),
    })
    .await;
    match encoded {
        Ok(Ok(bytes)) => {
            ([(header::CONTENT_TYPE, "application/octet-stream")], bytes).into_response()
        }
        Ok(Err(e)) => error(StatusCode::CONFLICT, e.to_string()),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

async fn clusters(State(s): State<AppState>) -> Response {
    match s.live.clusters() {
        Some(c) => axum::Json(c.as_ref().clone()).into_response(),
        None => error(
            StatusCode::CONFLICT,
            "no clusters: only the hierarchical method with --clustering on builds a cluster tree",
        ),
    }
}

async fn events(State(s): State<AppState>) -> impl IntoResponse {
    let live = s.live.clone();
    let stream = WatchStream::new(live.subscribe())
        .throttle(Duration::from_millis(50))
        .map(move |_| {
            let event = Event::default()
                .event("state")
                .json_data(live.summary())
                .unwrap_or_else(|_| Event::default().event("state"));
            Ok::<_, Infallible>(event)
        });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ControlRequest {
    action: String,
}

const CONTROL_HELP: &str =
    r#"send {"action": "pause" | "resume" | "step" | "stop" | "save"} as JSON"#;

async fn control(State(s): State<AppState>, body: Bytes) -> Response {
    let request: ControlRequest = match parse_body(&body, "control message", CONTROL_HELP) {
        Ok(r) => r,
        Err(e) => return e,
    };
    let mode = match request.action.as_str() {
        "pause" => Mode::Paused,
        "resume" => Mode::Running,
        "step" => Mode::Step,
        "stop" => Mode::Stopping,
        "save" => {
            let Some(save) = s.save.clone() else {
                return error(
                    StatusCode::CONFLICT,
                    "nothing to save: this view shows a saved file",
                );
            };
            return match tokio::task::spawn_blocking(move || save()).await {
                Ok(Ok(message)) => {
                    axum::Json(serde_json::json!({ "saved": message })).into_response()
                }
                Ok(Err(message)) => error(StatusCode::INTERNAL_SERVER_ERROR, message),
                Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
            };
        }
        other => {
            return error(
                StatusCode::BAD_REQUEST,
                format!("unknown action `{other}`: {CONTROL_HELP}"),
            );
        }
    };
    s.live.set_mode(mode);
    axum::Json(s.live.summary()).into_response()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PickRequest {
    origin: [f64; 3],
    direction: [f64; 3],
}

async fn pick(State(s): State<AppState>, body: Bytes) -> Response {
    let usage = r#"send {"origin": [x, y, z], "direction": [x, y, z]}"#;
    let request: PickRequest = match parse_body(&body, "pick", usage) {
        Ok(r) => r,
        Err(e) => return e,
    };
    let origin = Vec3::from_array(request.origin);
    let dir = Vec3::from_array(request.direction);
    if !(origin.is_finite() && dir.is_finite() && dir.length_squared() > 0.0) {
        return error(
            StatusCode::BAD_REQUEST,
            "a pick needs a finite origin and a non-zero finite direction",
        );
    }
    let live = s.live.clone();
    match tokio::task::spawn_blocking(move || live.pick(origin, dir, PICK_TIMEOUT)).await {
        Ok(Ok(p)) => axum::Json(p).into_response(),
        Ok(Err(e @ PickError::Miss)) => error(StatusCode::NOT_FOUND, e.to_string()),
        Ok(Err(e @ PickError::Busy)) => error(StatusCode::SERVICE_UNAVAILABLE, e.to_string()),
        Err(e) => error(StatusCode::INTERNAL_SERVER_ERROR, e.to_string()),
    }
}

/// Serves `state` on `listener` until `shutdown` resolves; then lets open
/// requests finish for at most a second (event streams never finish on
/// their own).
pub async fn serve(
    listener: tokio::net::TcpListener,
    state: AppState,
    shutdown: impl std::future::Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let server = axum::serve(listener, router(state)).with_graceful_shutdown(async move {
        shutdown.await;
        let _ = tx.send(());
    });
    let server = tokio::spawn(async move { server.await });
    let _ = rx.await;
    match tokio::time::timeout(Duration::from_secs(1), server).await {
        Ok(Ok(result)) => result,
        Ok(Err(e)) => Err(std::io::Error::other(e)),
        Err(_) => Ok(()),
    }
}
