//! Watching and steering a solve: the live viewer (`radiosity view`) and
//! batch snapshots (`solve --snapshot-every N --snapshots DIR`).
//!
//! Both are [`Watch`](crate::solve::Watch)es on the solver's steps. The
//! viewer's [`Live`] session publishes frames of the current state, holds
//! the solver while the user has paused it, and answers the page's link
//! queries from the solver's own data; [`server`] serves the page (WebGL2,
//! embedded in the binary), the frames, a stream of state changes and the
//! controls on localhost.

pub mod frame;
pub mod server;
pub mod session;
pub mod snapshots;

pub use frame::DisplayMode;
pub use server::{AppState, CameraInfo, Content, SceneInfo};
pub use session::{
    Frame, Live, LiveOptions, MAX_PICKED_LINKS, Mode, Pick, PickError, PickedLink, StateSummary,
    Status,
};
pub use snapshots::{SnapshotError, SnapshotImage, SnapshotRecord, SnapshotWriter};
