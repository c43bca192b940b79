//! Experiments end to end through the binary: a tiny experiment with two replicates, a
//! two-stage curriculum chosen by `best_on_next` and an evaluation on two scenarios.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

mod common;

use common::run_binary;

const EXPERIMENT: &str = r#"
name = "tiny"
description = "A smoke experiment for the tests."
preset = "tiny"
seed = 3

[[run]]
name = "runs-4m"
scenarios = ["4m"]
steps = 300
replicates = 2
config = { envs = 4, eval_episodes = 4, checkpoint_every = 200, learning = { learning_starts = 100 } }

[[curriculum]]
name = "grow"
select = "best_on_next"
replicates = 2
selection_episodes = 4
config = { envs = 4, eval_episodes = 4, checkpoint_every = 200, learning = { learning_starts = 100 } }

[[curriculum.stage]]
scenarios = ["4m"]
steps = 200

[[curriculum.stage]]
scenarios = ["8m"]
steps = 200
epsilon_start = 0.5

[[evaluation]]
name = "both"
scenarios = ["4m", "8m"]
episodes = 4
players = ["na", "ra"]
"#;

/// Every file under `dir` (relative path, contents), in a stable order.
fn files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                out.push((
                    path.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&path).unwrap(),
                ));
            }
        }
    }
    out.sort();
    out
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_path(path)
        .unwrap();
    reader
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect())
        .collect()
}

/// The tiny experiment run directly, once for all the tests of this file that read it:
/// (the experiment file, its folder).
fn direct_run() -> &'static (PathBuf, PathBuf) {
    static RUN: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    RUN.get_or_init(|| {
        let root = common::fresh_dir("e2e");
        let file = root.join("tiny.toml");
        std::fs::write(&file, EXPERIMENT).unwrap();
        let direct = root.join("direct");
        let (ok, stdout, stderr) = run_binary(&[
            "experiment",
            file.to_str().unwrap(),
            "--out",
            direct.to_str().unwrap(),
            "--jobs",
            "2",
            "--device",
            "cpu",
        ]);
        assert!(ok, "experiment failed:\n{stdout}\n{stderr}");
        // 2 runs + 2 first-stage + 1 selection + 2 second-stage trainings, 2 scripted + 4
        // model evaluations.
        assert!(
            stderr.contains("13 jobs ran, 0 were already done, 0 failed"),
            "{stderr}"
        );
        (file, direct)
    })
}

#[test]
fn the_report_has_its_sections_and_score_tables() {
    let (_, direct) = direct_run();
    let report = std::fs::read_to_string(direct.join("report.md")).unwrap();
    assert!(report.contains("All 13 jobs are done."), "{report}");
    for section in [
        "## Training runs",
        "## Curriculum selections",
        "## Evaluation `both`",
        "### Variants compared",
        "## Training curves",
    ] {
        assert!(
            report.contains(section),
            "no {section} in the report:\n{report}"
        );
    }
    // The score matrix: a row per replicate of each model group, then the scripted players.
    let matrix = csv_rows(&direct.join("tables/both-replicates.csv"));
    assert_eq!(matrix[0], ["model", "4m", "8m"]);
    let models: Vec<&str> = matrix[1..].iter().map(|r| r[0].as_str()).collect();
    assert_eq!(
        models,
        [
            "runs-4m/seed3",
            "runs-4m/seed4",
            "grow/stage2-8m/seed3",
            "grow/stage2-8m/seed4",
            "*NA* (scripted)",
            "*RA* (scripted)"
        ]
    );
    for row in &matrix[1..] {
        for cell in &row[1..] {
            let score: f64 = cell
                .parse()
                .unwrap_or_else(|_| panic!("a score, not {cell:?}"));
            assert!((0.0..=1.0).contains(&score));
        }
    }
    // The same episodes' attack clicks on an enemy: NA makes none, RA's random ones count.
    let clicks = csv_rows(&direct.join("tables/both-attack-on-enemy.csv"));
    assert_eq!(clicks[0], matrix[0]);
    let by_player = |name: &str| clicks.iter().find(|r| r[0] == name).unwrap()[1..].to_vec();
    assert_eq!(by_player("*NA* (scripted)"), ["–", "–"]);
    for cell in by_player("*RA* (scripted)") {
        assert!(
            (0.0..=1.0).contains(&cell.parse::<f64>().unwrap()),
            "{cell}"
        );
    }
    assert!(report.contains("### Attack clicks on an enemy per replicate"));
    let aggregate = csv_rows(&direct.join("tables/both-aggregate.csv"));
    assert_eq!(
        aggregate[0],
        [
            "group",
            "replicates",
            "4m mean",
            "4m max",
            "8m mean",
            "8m max"
        ]
    );
    assert_eq!(aggregate[1][..2], ["runs-4m".to_string(), "2".to_string()]);
    assert_eq!(
        aggregate[2][..2],
        ["grow/stage2-8m".to_string(), "2".to_string()]
    );
    // Mean never above max.
    for row in &aggregate[1..3] {
        let v: Vec<f64> = row[2..].iter().map(|c| c.parse().unwrap()).collect();
        assert!(v[0] <= v[1] && v[2] <= v[3], "{row:?}");
    }
}

#[test]
fn best_on_next_starts_the_next_stage_from_the_best_model_on_its_scenarios() {
    let (_, direct) = direct_run();
    // best_on_next: both second-stage models start from the first-stage model that scored
    // best on 8m, and the report and config say so.
    let selection: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(direct.join("grow/stage1-4m/selection.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(selection["scenarios"], serde_json::json!(["8m"]));
    let candidates = selection["candidates"].as_array().unwrap();
    // The best score; among equal scores the first candidate (the selection's stable sort).
    let top = candidates
        .iter()
        .map(|c| c[1].as_f64().unwrap())
        .fold(f64::NEG_INFINITY, f64::max);
    let best = candidates
        .iter()
        .find(|c| c[1].as_f64().unwrap() == top)
        .unwrap()[0]
        .clone();
    assert_eq!(
        selection["chosen"],
        serde_json::json!([best.clone(), best.clone()])
    );
    let stage2: toml::Table = toml::from_str(
        &std::fs::read_to_string(direct.join("grow/stage2-8m/seed4/config.toml")).unwrap(),
    )
    .unwrap();
    assert_eq!(stage2["init_from"].as_str(), best.as_str());
    assert_eq!(
        stage2["train"]["exploration"]["epsilon_start"].as_float(),
        Some(0.5)
    );
}

#[test]
fn the_report_shows_each_group_s_curves() {
    let (_, direct) = direct_run();
    let report = std::fs::read_to_string(direct.join("report.md")).unwrap();
    // Curves: PNG files, one reward and one action-function chart per group.
    for group in ["runs-4m", "grow--stage1-4m", "grow--stage2-8m"] {
        for kind in ["reward", "functions", "greedy", "values"] {
            let png = std::fs::read(direct.join(format!("plots/{group}-{kind}.png"))).unwrap();
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
            assert!(png.len() > 5_000, "{group}-{kind}.png is nearly empty");
            assert!(report.contains(&format!("plots/{group}-{kind}.png")));
        }
    }
}

#[test]
fn a_rerun_trains_nothing_and_writes_the_identical_report() {
    let (file, direct) = direct_run();
    let (file_arg, direct_arg) = (file.to_str().unwrap(), direct.to_str().unwrap());
    // Rerunning trains nothing and writes the identical report.
    let before = files(direct);
    let (ok, _, stderr) = run_binary(&[
        "experiment",
        file_arg,
        "--out",
        direct_arg,
        "--device",
        "cpu",
    ]);
    assert!(ok, "{stderr}");
    assert!(
        stderr.contains("0 jobs ran, 13 were already done"),
        "{stderr}"
    );
    let after = files(direct);
    let without_logs = |f: &Vec<(PathBuf, Vec<u8>)>| -> Vec<(PathBuf, Vec<u8>)> {
        f.iter()
            .filter(|(p, _)| !p.starts_with("logs"))
            .cloned()
            .collect()
    };
    assert_eq!(
        without_logs(&before),
        without_logs(&after),
        "a rerun changed files"
    );
}

#[test]
fn emitted_job_lines_run_by_a_shell_loop_make_the_same_folders() {
    let (file, direct) = direct_run();
    let (file_arg, direct_arg) = (file.to_str().unwrap(), direct.to_str().unwrap());
    let root = common::fresh_dir("emitted");
    // The emitted job lines, run in order by a plain shell loop, make the same folders.
    let emitted = root.join("emitted");
    let jobs_dir = root.join("jobs");
    let (ok, _, stderr) = run_binary(&[
        "experiment",
        file_arg,
        "--out",
        emitted.to_str().unwrap(),
        "--device",
        "cpu",
        "--emit-jobs",
        jobs_dir.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let lines = std::fs::read_to_string(jobs_dir.join("jobs.txt")).unwrap();
    assert_eq!(lines.lines().count(), 13);
    for script in ["slurm.sh", "parallel.sh", "wave-0.txt"] {
        assert!(jobs_dir.join(script).exists(), "no {script}");
    }
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_skirmish")).parent().unwrap();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let status = Command::new("bash")
        .arg("-c")
        .arg(format!(
            "set -e; while read -r line; do eval \"$line\"; done < {}",
            jobs_dir.join("jobs.txt").display()
        ))
        .env("PATH", path)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let (ok, _, stderr) = run_binary(&[
        "experiment",
        file_arg,
        "--out",
        emitted.to_str().unwrap(),
        "--device",
        "cpu",
        "--collect",
    ]);
    assert!(ok, "{stderr}");
    // Same contents once the folder's own path is taken out; model files hold burn's
    // random parameter ids, so they are compared by the scores they produce instead.
    let relocate = |bytes: &[u8]| -> String {
        String::from_utf8_lossy(bytes)
            .replace(direct_arg, "OUT")
            .replace(emitted.to_str().unwrap(), "OUT")
    };
    let comparable = |dir: &Path| -> Vec<(PathBuf, String)> {
        files(dir)
            .into_iter()
            .filter(|(p, _)| !p.starts_with("logs") && p.extension().is_none_or(|e| e != "bpk"))
            .map(|(p, b)| (p, relocate(&b)))
            .collect()
    };
    let (a, b) = (comparable(direct), comparable(&emitted));
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    for ((path, x), (_, y)) in a.iter().zip(&b) {
        assert_eq!(
            x,
            y,
            "{} differs between the direct and the emitted run",
            path.display()
        );
    }
}

#[test]
fn malformed_experiment_files_name_file_line_and_field() {
    let root = common::fresh_dir("malformed");
    let cases = [
        (
            "name = \"x\"\n\n[[run]]\nname = \"a\"\nscenarios = [\"8m\"]\nsteps = \"many\"\n",
            ":6:",
            "steps",
        ),
        (
            "name = \"x\"\n[[run]]\nname = \"a\"\nscenarios = [\"8m\"]\nsteps = 10\n[[evaluation]]\nname = \"e\"\nmodels = [\"b\"]\nscenarios = [\"8m\"]\n",
            ":8:",
            "models",
        ),
        (
            "name = \"x\"\n[[run]]\nname = \"a\"\nscenarios = [\"8m\"]\nsteps = 10\nconfig = { learning = { learnig_rate = 1 } }\n",
            ":6:",
            "config.learning.learnig_rate",
        ),
        (
            "name = \"x\"\n[[curriculum]]\nname = \"c\"\nselect = \"best_of_all\"\n",
            ":4:",
            "select",
        ),
    ];
    for (i, (text, line, field)) in cases.iter().enumerate() {
        let file = root.join(format!("bad{i}.toml"));
        std::fs::write(&file, text).unwrap();
        let (ok, _, stderr) = run_binary(&[
            "experiment",
            file.to_str().unwrap(),
            "--emit-jobs",
            root.join("jobs").to_str().unwrap(),
        ]);
        assert!(!ok);
        assert!(
            stderr.contains(&format!("bad{i}.toml{line}")) && stderr.contains(field),
            "case {i}: {stderr}"
        );
    }
}

/// A training job killed by SIGKILL part-way resumes from its last checkpoint when the job
/// runs again, and ends as the uninterrupted job does.
#[test]
fn an_interrupted_training_job_resumes_where_it_stopped() {
    let root = common::fresh_dir("interrupted");
    let file = root.join("one.toml");
    std::fs::write(
        &file,
        r#"
name = "one"
description = "One training job."
preset = "tiny"
seed = 5

[[run]]
name = "r"
scenarios = ["8m"]
steps = 1600
config = { checkpoint_every = 80, eval_episodes = 4 }
"#,
    )
    .unwrap();
    let file = file.to_str().unwrap();
    let jobs = root.join("jobs");
    let (ok, _, err) = run_binary(&["experiment", file, "--emit-jobs", jobs.to_str().unwrap()]);
    assert!(ok, "{err}");
    let line = std::fs::read_to_string(jobs.join("jobs.txt")).unwrap();
    let id = line.trim().rsplit("--job ").next().unwrap().to_string();
    let job = |out: &Path| -> Command {
        let mut command = Command::new(env!("CARGO_BIN_EXE_skirmish"));
        command
            .args([
                "experiment",
                file,
                "--device",
                "cpu",
                "--threads",
                "1",
                "--job",
                &id,
            ])
            .arg("--out")
            .arg(out)
            .env("RAYON_NUM_THREADS", "1");
        command
    };
    let run_dir = |out: &Path| out.join("r").join("seed5");

    let whole = root.join("whole");
    assert!(job(&whole).output().unwrap().status.success());

    let cut = root.join("cut");
    let mut child = job(&cut)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let checkpoint = run_dir(&cut).join("checkpoint.toml");
    while !std::fs::read_to_string(&checkpoint).is_ok_and(|t| t.contains("env_steps = 400\n")) {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let again = job(&cut).output().unwrap();
    let log = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{log}");
    assert!(log.contains("resumed"), "{log}");
    for name in ["metrics.csv", "eval.json"] {
        assert_eq!(
            std::fs::read_to_string(run_dir(&cut).join(name)).unwrap(),
            std::fs::read_to_string(run_dir(&whole).join(name)).unwrap(),
            "{name}"
        );
    }
}

/// The processes whose parent is `parent`, and whether each still runs (not a zombie).
#[cfg(target_os = "linux")]
fn children_of(parent: u32) -> Vec<u32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|entry| {
            let pid: u32 = entry.ok()?.file_name().to_str()?.parse().ok()?;
            let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
            // After "pid (comm) ": the state, then the parent's pid.
            let mut fields = stat[stat.rfind(')')? + 2..].split(' ');
            let (_state, ppid) = (fields.next()?, fields.next()?.parse::<u32>().ok()?);
            (ppid == parent).then_some(pid)
        })
        .collect()
}

#[cfg(target_os = "linux")]
fn is_running(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        let state = stat.rfind(')').and_then(|i| stat[i + 2..].chars().next());
        state.is_some_and(|s| s != 'Z' && s != 'X')
    })
}

/// `skirmish experiment --jobs 2` killed by SIGKILL (no destructor runs) takes its two
/// running jobs with it.
#[cfg(target_os = "linux")]
#[test]
fn an_experiment_killed_by_sigkill_leaves_no_job_running() {
    let root = common::fresh_dir("sigkilled");
    let file = root.join("two.toml");
    std::fs::write(
        &file,
        r#"
name = "two"
description = "Two trainings long enough to be killed."
preset = "tiny"

[[run]]
name = "long"
scenarios = ["8m"]
steps = 10000000
replicates = 2
"#,
    )
    .unwrap();
    let mut experiment = Command::new(env!("CARGO_BIN_EXE_skirmish"))
        .arg("experiment")
        .arg(&file)
        .arg("--out")
        .arg(root.join("out"))
        .args(["--jobs", "2", "--threads", "1", "--device", "cpu"])
        .env("RAYON_NUM_THREADS", "1")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    let jobs = loop {
        let jobs = children_of(experiment.id());
        if jobs.len() == 2 {
            break jobs;
        }
        assert!(
            started.elapsed().as_secs() < 60,
            "the jobs did not start: {jobs:?}"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    experiment.kill().unwrap(); // SIGKILL
    experiment.wait().unwrap();
    let killed = std::time::Instant::now();
    while jobs.iter().any(|&pid| is_running(pid)) {
        assert!(
            killed.elapsed().as_secs() < 10,
            "jobs still running 10 s after the experiment was killed: {jobs:?}"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}
