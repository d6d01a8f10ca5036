//! The live viewer and batch snapshots.

mod browser;
mod endpoints;
mod snapshots;
mod support;
mod watch;
