//! How far along is long work? Solvers, the path tracer and the renderer tell
//! a [`Progress`] what stage they are in and how many of its steps are done;
//! the library never prints, so the caller decides what to show (the command
//! line draws a bar on a terminal and nothing in a pipe). [`Quiet`] ignores
//! everything.

/// Receives the progress of long work. Calls may come from several threads.
pub trait Progress: Sync {
    /// A stage begins: what it is, and how many steps it has (0: unknown).
    fn stage(&self, name: &str, steps: u64);
    /// `n` more steps of the current stage are done.
    fn advance(&self, n: u64);
    /// A short status line for the current stage (a residual, a link count).
    fn note(&self, text: &str);
}

/// Progress that nobody watches.
#[derive(Clone, Copy, Debug, Default)]
pub struct Quiet;

impl Progress for Quiet {
    fn stage(&self, _: &str, _: u64) {}
    fn advance(&self, _: u64) {}
    fn note(&self, _: &str) {}
}
