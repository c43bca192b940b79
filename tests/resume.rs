//! Resuming interrupted training runs: real `skirmish train` processes killed with
//! SIGKILL (during checkpoint writes too), then `train --resume`, against an
//! uninterrupted run of the same configuration.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rand::{RngExt, SeedableRng};
use skirmish::agent::Model;
use skirmish::agent::resume;
use skirmish::agent::run::{self, METRICS_FILE};

mod common;

const STEPS: &str = "2400";

/// Overrides of the tiny preset: a checkpoint every `every` env steps.
fn config_file(dir: &Path, every: u64) -> PathBuf {
    let path = dir.join(format!("checkpoint-every-{every}.toml"));
    std::fs::write(&path, format!("checkpoint_every = {every}\n")).unwrap();
    path
}

/// `skirmish train <args>` on one thread, on the CPU, its stdout dropped.
fn skirmish_train(args: &[&OsStr], stderr: Stdio) -> Child {
    Command::new(env!("CARGO_BIN_EXE_skirmish"))
        .args(["train", "--device", "cpu", "--threads", "1"])
        .args(args)
        .env("RAYON_NUM_THREADS", "1")
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap()
}

fn train(out: &Path, config: &Path, stderr: Stdio) -> Child {
    let args = [
        "--preset",
        "tiny",
        "--scenario",
        "8m",
        "--steps",
        STEPS,
        "--seed",
        "3",
    ];
    let mut args: Vec<&OsStr> = args.iter().map(OsStr::new).collect();
    args.extend([OsStr::new("--config"), config.as_os_str()]);
    args.extend([OsStr::new("--out"), out.as_os_str()]);
    skirmish_train(&args, stderr)
}

fn resume_run(out: &Path, stderr: Stdio) -> Child {
    skirmish_train(&[OsStr::new("--resume"), out.as_os_str()], stderr)
}

/// Waits for a child started with stderr piped; its stderr.
fn finish(child: Child) -> String {
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
    assert!(output.status.success(), "the run failed: {stderr}");
    stderr
}

fn kill(mut child: Child) {
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
}

/// Names in the run directory that a finished run must not keep: temporary files and
/// folders of interrupted writes, and resume folders.
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.') || n.starts_with("resume-"))
        .collect()
}

/// What a killed run directory must offer: a readable configuration; once it has a
/// checkpoint, a loadable model and the resume folder it names, whole.
fn check_loads(dir: &Path) {
    run::read_run_config(dir).unwrap();
    let Some(info) = run::read_checkpoint(dir).unwrap() else {
        return;
    };
    Model::load(dir, &burn::tensor::Device::flex()).unwrap();
    let name = info
        .resume
        .expect("an unfinished checkpoint names its resume folder");
    let (folder, state) = resume::read_state(dir, &name).unwrap();
    assert_eq!(state.env_steps, info.env_steps);
    for file in [
        resume::ONLINE_FILE,
        resume::TARGET_FILE,
        resume::OPTIMIZER_FILE,
        resume::MEMORY_FILE,
    ] {
        assert!(folder.join(file).is_file(), "{name}/{file} is missing");
    }
}

/// The Q values of a finished validated run's last networks (with `ema_decay`, the last
/// average) on a few states of 8m: equal only if the networks are.
fn last_q_values(dir: &Path) -> Vec<skirmish::agent::greedy::QRow> {
    let device = burn::tensor::Device::flex();
    let model = Model::load_networks(dir, run::Networks::Last, &device).unwrap();
    let scenario = model.adapt(&common::scenario("8m"));
    let policy = model.policy(&scenario);
    let states = common::observed_states("8m", &policy.input, 8);
    policy.q_values(&states.iter().collect::<Vec<_>>())
}

/// The "N env steps, N episodes, N learner updates" line a finished run prints.
fn counts(stderr: &str) -> String {
    let line = stderr
        .lines()
        .find(|l| l.contains("learner updates in"))
        .unwrap_or_else(|| panic!("no summary line in {stderr}"));
    line[..line.find(" in ").unwrap()].to_string()
}

/// The run without interruption: its directory and its summary line.
fn uninterrupted(root: &Path, config: &Path) -> (PathBuf, String) {
    let dir = root.join("uninterrupted");
    let stderr = finish(train(&dir, config, Stdio::piped()));
    (dir, counts(&stderr))
}

/// Waits until the run's checkpoint record names an env step that `wanted` accepts.
fn wait_for_checkpoint(dir: &Path, wanted: impl Fn(u64) -> bool) {
    while !run::read_checkpoint(dir).is_ok_and(|c| c.is_some_and(|c| wanted(c.env_steps))) {
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn same_files(a: &Path, b: &Path, file: &str) {
    assert_eq!(
        std::fs::read_to_string(a.join(file)).unwrap(),
        std::fs::read_to_string(b.join(file)).unwrap(),
        "{file} differs"
    );
}

/// Env steps between the kill test's checkpoints.
const CHECKPOINT_EVERY: u64 = 24;

#[test]
fn ten_kills_at_random_moments_all_recover_and_the_run_ends_as_an_uninterrupted_one() {
    let root = common::fresh_dir("kills");
    // A checkpoint every 3 rounds of the 8 environments: the run spends much of its time
    // writing them.
    let config = config_file(&root, CHECKPOINT_EVERY);
    let (reference, reference_counts) = uninterrupted(&root, &config);

    let dir = root.join("killed");
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    let mut torn = 0;
    for kill_number in 0..10 {
        let child = match kill_number {
            0 => train(&dir, &config, Stdio::null()),
            _ => resume_run(&dir, Stdio::null()),
        };
        let started = Instant::now();
        let steps = || {
            run::read_checkpoint(&dir)
                .ok()
                .flatten()
                .map(|c| c.env_steps)
        };
        if kill_number % 2 == 0 {
            // Start-up takes a few hundred milliseconds; the run itself a few seconds. A
            // random moment, but before the run is a random 1-10 checkpoints further on,
            // so that all ten kills land before its end however fast the machine is.
            let moment = Duration::from_millis(rng.random_range(400..2500));
            let limit = steps().unwrap_or(0) + CHECKPOINT_EVERY * rng.random_range(1..=10);
            while started.elapsed() < moment && steps().is_none_or(|s| s < limit) {
                std::thread::sleep(Duration::from_millis(1));
            }
        } else {
            // As soon as a new checkpoint's temporary folder appears (after the first
            // checkpoint of this process: by then what earlier kills left is removed),
            // plus a random instant of its write.
            let before = steps();
            let writing = || {
                leftovers(&dir)
                    .iter()
                    .any(|n| n.ends_with(run::PARTIAL_SUFFIX))
            };
            while (steps() == before || !writing()) && started.elapsed() < Duration::from_secs(20) {
                std::thread::sleep(Duration::from_micros(200));
            }
            std::thread::sleep(Duration::from_micros(rng.random_range(0..3000)));
        }
        kill(child);
        eprintln!(
            "kill {kill_number} after {:?}: checkpoint at env step {:?}",
            started.elapsed(),
            run::read_checkpoint(&dir).unwrap().map(|c| c.env_steps)
        );
        check_loads(&dir);
        // Kills inside a checkpoint leave a temporary file or folder, or a resume folder
        // that checkpoint.toml does not name yet.
        let named = run::read_checkpoint(&dir).unwrap().and_then(|c| c.resume);
        torn += usize::from(leftovers(&dir).iter().any(|n| Some(n) != named.as_ref()));
    }
    let stderr = finish(resume_run(&dir, Stdio::piped()));
    eprintln!("{torn} of 10 kills landed inside a checkpoint write");
    assert!(leftovers(&dir).is_empty(), "left: {:?}", leftovers(&dir));
    let info = run::read_checkpoint(&dir).unwrap().unwrap();
    assert!(info.finished && info.env_steps == STEPS.parse::<u64>().unwrap());
    // Each resume played its episodes in flight again bit-exactly and continued with the
    // same random streams: the run ends as if it had never stopped.
    assert_eq!(counts(&stderr), reference_counts);
    same_files(&dir, &reference, METRICS_FILE);
    same_files(&dir, &reference, run::EVAL_FILE);
}

#[test]
fn a_run_resumed_at_a_checkpoint_boundary_matches_the_uninterrupted_run() {
    let root = common::fresh_dir("boundary");
    // Validated every 240 env steps, delivering a moving average: the resume at 800 must
    // bring back the best networks (of 240, 480 or 720), the validations so far and the
    // average.
    let config = root.join("validated.toml");
    std::fs::write(
        &config,
        "checkpoint_every = 80\n[learning]\nema_decay = 0.999\n\
         [validation]\nevery = 240\nepisodes = 4\n",
    )
    .unwrap();
    let (reference, reference_counts) = uninterrupted(&root, &config);
    let dir = root.join("resumed");
    let child = train(&dir, &config, Stdio::null());
    wait_for_checkpoint(&dir, |steps| steps == 800);
    kill(child);
    let stderr = finish(resume_run(&dir, Stdio::piped()));
    // Env steps, episodes and learner updates.
    assert_eq!(counts(&stderr), reference_counts);
    let rows = |d: &Path| {
        std::fs::read_to_string(d.join(METRICS_FILE))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(rows(&dir), rows(&reference));
    same_files(&dir, &reference, METRICS_FILE);
    // The validations, the step of the delivered networks, and their evaluation (model
    // files differ in burn's random parameter ids).
    for file in [run::VALIDATION_FILE, run::CHECKPOINT_FILE, run::EVAL_FILE] {
        same_files(&dir, &reference, file);
    }
    let info = run::read_checkpoint(&reference).unwrap().unwrap();
    assert!(
        info.model_env_step.is_some(),
        "a validated run names its model's step"
    );
    assert_eq!(last_q_values(&dir), last_q_values(&reference));
    // A finished run says so and changes nothing.
    let again = finish(resume_run(&dir, Stdio::piped()));
    assert!(again.contains("finished at 2400 env steps"), "{again}");
    same_files(&dir, &reference, METRICS_FILE);
}

#[test]
fn resuming_refuses_what_it_cannot_continue() {
    let root = common::fresh_dir("refusals");
    // Not a run directory.
    let (ok, _, err) = common::run_binary(&["train", "--resume", root.to_str().unwrap()]);
    assert!(!ok && err.contains("not a run directory"), "{err}");
    // --resume takes the run's own configuration; others conflict.
    let (ok, _, err) = common::run_binary(&["train", "--resume", "x", "--steps", "5"]);
    assert!(!ok && err.contains("cannot be used with"), "{err}");
    // A checkpoint that another version of skirmish wrote.
    let config = config_file(&root, 80);
    let dir = root.join("run");
    let child = train(&dir, &config, Stdio::null());
    wait_for_checkpoint(&dir, |_| true);
    // Not while another process trains in it.
    let output = resume_run(&dir, Stdio::piped()).wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && err.contains("another process is training"),
        "{err}"
    );
    kill(child);
    let info = run::read_checkpoint(&dir).unwrap().unwrap();
    let state_file = dir.join(info.resume.unwrap()).join(resume::STATE_FILE);
    let text = std::fs::read_to_string(&state_file).unwrap();
    let version = format!("\"version\":\"{}\"", resume::VERSION);
    assert!(text.contains(&version));
    std::fs::write(
        &state_file,
        text.replace(&version, "\"version\":\"0.0.1-old\""),
    )
    .unwrap();
    let output = resume_run(&dir, Stdio::piped()).wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && err.contains("written by skirmish 0.0.1-old"),
        "{err}"
    );
}
