//! How long work (training, evaluation, an experiment's jobs) reports how far it got:
//! the command line draws an `indicatif` bar, everyone else passes [`Unwatched`].

/// A receiver of progress. Every method does nothing unless implemented.
pub trait Progress: Sync {
    /// `delta` more units done.
    fn inc(&self, _delta: u64) {}
    /// `position` units done in all.
    fn set_position(&self, _position: u64) {}
    /// What is being done now.
    fn set_message(&self, _message: String) {}
    /// The work has ended.
    fn finish(&self) {}
}

/// Progress nobody watches.
pub struct Unwatched;

impl Progress for Unwatched {}

#[cfg(feature = "learning")]
impl Progress for indicatif::ProgressBar {
    fn inc(&self, delta: u64) {
        indicatif::ProgressBar::inc(self, delta);
    }

    fn set_position(&self, position: u64) {
        indicatif::ProgressBar::set_position(self, position);
    }

    fn set_message(&self, message: String) {
        indicatif::ProgressBar::set_message(self, message);
    }

    fn finish(&self) {
        indicatif::ProgressBar::finish(self);
    }
}
