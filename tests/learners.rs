//! `train --learners N`: independent learners, each a real `skirmish train` process in a
//! run directory of its own, and the best-validated one delivered.

use std::path::Path;

use skirmish::agent::learners::{self, learner_dir};
use skirmish::agent::run::{self, CONFIG_FILE, LEARNERS_FILE, MODEL_FILE, VALIDATION_FILE};
use skirmish::agent::{Model, Validation};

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

#[test]
fn learners_train_as_they_would_alone_and_the_best_validated_is_delivered() {
    let root = common::fresh_dir("learners");
    let config = validated_config(&root);
    let dir = root.join("run");
    let out = dir.display().to_string();
    let (ok, stderr) = train(&[
        "--seed",
        "1",
        "--learners",
        "2",
        "--threads",
        "2",
        "--config",
        &config,
        "--out",
        &out,
    ]);
    assert!(ok, "{stderr}");

    let record = learners::read_learners(&dir).unwrap().unwrap();
    // Seed 1 of a 2-learner run: seeds 2 and 3, apart from seed 0's 0 and 1.
    assert_eq!(record.seeds, vec![2, 3]);
    let scores: Vec<f64> = (0..2).map(|i| best_score(&learner_dir(&dir, i))).collect();
    assert_eq!(record.best_validation, scores);
    let chosen = learners::best_learner(&scores).unwrap();
    assert_eq!(record.chosen, Some(chosen));

    // The run directory is the chosen learner's run.
    let from = learner_dir(&dir, chosen);
    for file in [MODEL_FILE, VALIDATION_FILE, CONFIG_FILE] {
        assert_eq!(
            std::fs::read(dir.join(file)).unwrap(),
            std::fs::read(from.join(file)).unwrap(),
            "{file}"
        );
    }
    assert_eq!(
        run::read_run_config(&dir).unwrap().seed,
        record.seeds[chosen]
    );
    Model::load(&dir, &burn::tensor::Device::flex()).unwrap();

    // A learner trains exactly as the same seed alone (one training per process).
    let alone = root.join("alone");
    let (ok, stderr) = train(&[
        "--seed",
        "2",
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
    let seeds_only = format!("seeds = {:?}\n", record.seeds);
    std::fs::write(dir.join(LEARNERS_FILE), seeds_only).unwrap();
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
