//! `train --learners N`: independent learners, each a real `skirmish train` process in a
//! run directory of its own, and the best of their networks on fresh episodes delivered.

use std::path::Path;

use skirmish::agent::learners::{self, learner_dir};
use skirmish::agent::run::{
    self, CONFIG_FILE, EVAL_FILE, LAST_MODEL_FILE, LEARNERS_FILE, MODEL_FILE, Networks,
    VALIDATION_FILE,
};
use skirmish::agent::{Model, Validation};
use skirmish::eval::EvalRow;

mod common;

/// The tiny preset, validated often enough for the learners to differ.
fn validated_config(dir: &Path) -> String {
    let path = dir.join("validated.toml");
    std::fs::write(&path, "[validation]\nevery = 500\nepisodes = 20\n").unwrap();
    path.display().to_string()
}

fn train(extra: &[&str]) -> (bool, String) {
    let mut args = vec!["train", "--preset", "tiny", "--scenario", "4m"];
    args.extend(["--steps", "1500", "--device", "cpu"]);
    args.extend(extra);
    let (ok, _, stderr) = common::run_binary(&args);
    (ok, stderr)
}

fn validations(dir: &Path) -> Vec<Validation> {
    serde_json::from_slice(&std::fs::read(dir.join(VALIDATION_FILE)).unwrap()).unwrap()
}

fn best_score(dir: &Path) -> f64 {
    validations(dir)
        .iter()
        .map(|v| v.score)
        .fold(f64::MIN, f64::max)
}

/// `skirmish eval`'s greedy score of a run's networks on 4m.
fn eval_score(dir: &Path, last: bool, episodes: u32, seed: u64) -> f64 {
    let (dir, episodes, seed) = (
        dir.display().to_string(),
        episodes.to_string(),
        seed.to_string(),
    );
    let mut args = vec![
        "eval",
        "--model",
        &dir,
        "--scenario",
        "4m",
        "--device",
        "cpu",
    ];
    args.extend(["--episodes", &episodes, "--seed", &seed]);
    if last {
        args.push("--last");
    }
    let (ok, stdout, stderr) = common::run_binary(&args);
    assert!(ok, "{stderr}");
    let row = stdout
        .lines()
        .find(|l| l.contains(&dir))
        .expect("the model's row");
    // | scenario | player | episodes | wins | draws | losses | score | on an enemy |
    let score = row.split('|').nth(7).unwrap();
    score.trim().parse().unwrap()
}

#[test]
fn learners_train_as_they_would_alone_and_the_best_networks_are_delivered() {
    let root = common::fresh_dir("learners");
    let config = validated_config(&root);
    let dir = root.join("run");
    let out = dir.display().to_string();
    let (ok, stderr) = train(&[
        "--seed",
        "11",
        "--learners",
        "2",
        "--threads",
        "2",
        "--config",
        &config,
        "--selection-episodes",
        "40",
        "--out",
        &out,
    ]);
    assert!(ok, "{stderr}");

    let record = learners::read_learners(&dir).unwrap().unwrap();
    // Seed 11 of a 2-learner run: seeds 22 and 23, apart from seed 10's 20 and 21.
    assert_eq!(record.seeds, vec![22, 23]);
    let scores: Vec<f64> = (0..2).map(|i| best_score(&learner_dir(&dir, i))).collect();
    assert_eq!(record.best_validation, scores);
    assert_eq!(record.selection_episodes, 40);
    assert_eq!(record.candidates.len(), 2);
    let (chosen, networks) = learners::best_candidate(&record.candidates).unwrap();
    assert_eq!(record.chosen, Some(chosen));
    assert_eq!(record.chosen_networks, Some(networks));
    // Learner 0's last networks win here, so the delivery puts them in the model's place.
    assert_eq!(networks, Networks::Last);

    // Each candidate's score is `skirmish eval`'s on the selection episodes.
    let seed = record.selection_seed.unwrap();
    for (i, scores) in record.candidates.iter().enumerate() {
        let learner = learner_dir(&dir, i);
        assert_eq!(scores.validated, eval_score(&learner, false, 40, seed));
        assert_eq!(scores.last, eval_score(&learner, true, 40, seed));
    }

    // The run directory is the chosen learner's run, delivering its last networks,
    // evaluated on the learner's own final-evaluation episodes.
    let from = learner_dir(&dir, chosen);
    for (file, source) in [
        (MODEL_FILE, LAST_MODEL_FILE),
        (VALIDATION_FILE, VALIDATION_FILE),
        (CONFIG_FILE, CONFIG_FILE),
    ] {
        assert_eq!(
            std::fs::read(dir.join(file)).unwrap(),
            std::fs::read(from.join(source)).unwrap(),
            "{file}"
        );
    }
    let delivered = run::read_run_config(&dir).unwrap();
    assert_eq!(delivered.seed, record.seeds[chosen]);
    assert_eq!(
        run::read_checkpoint(&dir).unwrap().unwrap().model_env_step,
        None
    );
    let rows: Vec<EvalRow> =
        serde_json::from_slice(&std::fs::read(dir.join(EVAL_FILE)).unwrap()).unwrap();
    let episodes = delivered.train.eval_episodes;
    assert_eq!(rows[0].episodes, episodes);
    assert_eq!(
        rows[0].score,
        eval_score(&dir, false, episodes, delivered.seed + 1)
    );
    Model::load(&dir, &burn::tensor::Device::flex()).unwrap();

    // A learner trains exactly as the same seed alone (one training per process).
    let alone = root.join("alone");
    let (ok, stderr) = train(&[
        "--seed",
        "22",
        "--threads",
        "1",
        "--config",
        &config,
        "--out",
        &alone.display().to_string(),
    ]);
    assert!(ok, "{stderr}");
    assert_eq!(validations(&alone), validations(&learner_dir(&dir, 0)));

    // Resuming a finished learners run trains nothing and delivers the same, also when
    // the delivery was cut off before the run directory got its configuration.
    let resume = || common::run_binary(&["train", "--device", "cpu", "--resume", &out]);
    let (ok, _, stderr) = resume();
    assert!(ok, "{stderr}");
    assert_eq!(learners::read_learners(&dir).unwrap().unwrap(), record);
    std::fs::remove_file(dir.join(CONFIG_FILE)).unwrap();
    let started = format!(
        "seeds = {:?}\nselection_episodes = 40\nselection_seed = {seed}\n",
        record.seeds
    );
    std::fs::write(dir.join(LEARNERS_FILE), started).unwrap();
    let (ok, _, stderr) = resume();
    assert!(ok, "{stderr}");
    assert_eq!(learners::read_learners(&dir).unwrap().unwrap(), record);
    assert!(dir.join(CONFIG_FILE).is_file());
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn learners_without_validation_are_refused_before_anything_is_written() {
    let root = common::fresh_dir("learners-unvalidated");
    let dir = root.join("run");
    let (ok, stderr) = train(&["--learners", "2", "--out", &dir.display().to_string()]);
    assert!(!ok);
    assert!(stderr.contains("validation off"), "{stderr}");
    assert!(!dir.exists());
    let _ = std::fs::remove_dir_all(&root);
}
