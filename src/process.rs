//! Child processes of this program, supervised: each spawned with its output in a log
//! file, and none left running unwatched. Dropping the [`Supervisor`] (an error, a
//! panic) kills its children; on Linux each child also gets SIGKILL when this process
//! dies however it dies (`PR_SET_PDEATHSIG`), since a SIGKILL runs no destructor.
//! Grandchildren are covered the same way: a child killed takes its own children along.

use std::ffi::OsStr;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::Duration;

use anyhow::Context as _;

/// What happens to a log file that exists already.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogFile {
    /// Appended to (a resumed job keeps what came before).
    Append,
    /// Started afresh.
    Replace,
}

/// A child that has ended, by the key it was spawned with.
#[derive(Debug)]
pub struct Ended<K> {
    pub key: K,
    /// Its exit status, or why it could not be waited for.
    pub status: std::io::Result<ExitStatus>,
}

impl<K> Ended<K> {
    pub fn succeeded(&self) -> bool {
        matches!(&self.status, Ok(status) if status.success())
    }
}

/// Runs one program in child processes, each known by a key of type `K`.
pub struct Supervisor<K> {
    program: PathBuf,
    running: Vec<(K, Child)>,
    /// How often [`Supervisor::next_ended`] looks at the children.
    poll: Duration,
}

impl<K> Supervisor<K> {
    /// Children that run this very program (its subcommands as jobs).
    pub fn of_this_program(poll: Duration) -> anyhow::Result<Self> {
        let program = std::env::current_exe().context("the path of this program")?;
        Ok(Self::new(program, poll))
    }

    pub fn new(program: PathBuf, poll: Duration) -> Self {
        Self {
            program,
            running: Vec::new(),
            poll,
        }
    }

    /// Children still running.
    pub fn running(&self) -> usize {
        self.running.len()
    }

    /// Starts `program ARGS` with stdout and stderr in `log` and no stdin.
    pub fn spawn<A: AsRef<OsStr>>(
        &mut self,
        key: K,
        args: impl IntoIterator<Item = A>,
        log: &Path,
        mode: LogFile,
    ) -> anyhow::Result<()> {
        let mut options = File::options();
        match mode {
            LogFile::Append => options.create(true).append(true),
            LogFile::Replace => options.create(true).write(true).truncate(true),
        };
        let log_file = options
            .open(log)
            .with_context(|| format!("cannot write {}", log.display()))?;
        let mut command = Command::new(&self.program);
        command
            .args(args)
            .stdin(Stdio::null())
            .stdout(log_file.try_clone()?)
            .stderr(log_file);
        die_with_parent(&mut command);
        let child = command
            .spawn()
            .with_context(|| format!("cannot start {}", self.program.display()))?;
        self.running.push((key, child));
        Ok(())
    }

    /// Waits until a child ends and returns it, calling `watch` at each look (a progress
    /// report, say); `None` when no child runs.
    pub fn next_ended(&mut self, mut watch: impl FnMut()) -> Option<Ended<K>> {
        loop {
            if self.running.is_empty() {
                return None;
            }
            for i in 0..self.running.len() {
                match self.running[i].1.try_wait() {
                    Ok(None) => {}
                    Ok(Some(status)) => return Some(self.remove(i, Ok(status))),
                    Err(e) => return Some(self.remove(i, Err(e))),
                }
            }
            watch();
            std::thread::sleep(self.poll);
        }
    }

    fn remove(&mut self, i: usize, status: std::io::Result<ExitStatus>) -> Ended<K> {
        let (key, _) = self.running.swap_remove(i);
        Ended { key, status }
    }
}

impl<K> Drop for Supervisor<K> {
    fn drop(&mut self) {
        for (_, child) in &mut self.running {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// On Linux: the child gets SIGKILL when the thread that spawned it ends (its parent
/// process dying included), and ends at once if the parent is already gone.
#[cfg(target_os = "linux")]
fn die_with_parent(command: &mut Command) {
    use std::os::unix::process::CommandExt as _;
    let parent = std::process::id();
    // SAFETY: between fork and exec only async-signal-safe calls: prctl, getppid, _exit.
    unsafe {
        command.pre_exec(move || {
            nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGKILL)?;
            if nix::unistd::getppid().as_raw() as u32 != parent {
                nix::libc::_exit(1);
            }
            Ok(())
        });
    }
}

#[cfg(not(target_os = "linux"))]
fn die_with_parent(_command: &mut Command) {}
