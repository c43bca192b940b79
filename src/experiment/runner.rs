//! Running a plan on this machine (each job in a process of its own, up to N at once) or
//! writing it out as job lines for a cluster scheduler.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::Context;

use super::plan::{EvaluateJob, JobKind, Plan, Subject};
use crate::agent::DeviceChoice;
use crate::process::{LogFile, Supervisor};
use crate::progress::Progress;
use crate::scenario::UnitTypes;

/// What every job's command line repeats, so that a job runs the same wherever it runs.
#[derive(Debug, Clone)]
pub struct JobCommand {
    pub unit_types: Option<PathBuf>,
    pub device: DeviceChoice,
}

impl JobCommand {
    /// The arguments after the program name that run job `id` of `plan` (without an id:
    /// that run the whole plan).
    pub fn args(&self, plan: &Plan, id: Option<&str>) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(path) = &self.unit_types {
            args.extend(["--unit-types".into(), path.display().to_string()]);
        }
        args.extend([
            "experiment".into(),
            plan.file.display().to_string(),
            "--out".into(),
            plan.out.display().to_string(),
        ]);
        let o = &plan.overrides;
        if let Some(preset) = &o.preset {
            args.extend(["--preset".into(), preset.clone()]);
        }
        if let Some(scale) = o.steps_scale {
            args.extend(["--steps-scale".into(), scale.to_string()]);
        }
        if let Some(episodes) = o.episodes {
            args.extend(["--episodes".into(), episodes.to_string()]);
        }
        args.extend(["--device".into(), self.device.name().into()]);
        if let Some(id) = id {
            args.extend(["--job".into(), id.into()]);
        }
        args
    }

    /// One shell line: `skirmish ARGS`, quoted where needed.
    pub fn line(&self, plan: &Plan, id: Option<&str>) -> String {
        std::iter::once("skirmish".to_string())
            .chain(self.args(plan, id).iter().map(|a| shell_quote(a)))
            .collect::<Vec<_>>()
            .join(" ")
    }
}

fn shell_quote(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-=:+,@%".contains(c));
    if plain {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

/// How a direct run went.
#[derive(Debug, Default)]
pub struct RunSummary {
    pub ran: usize,
    pub skipped: usize,
    /// (job id, its log file).
    pub failed: Vec<(String, PathBuf)>,
    /// Jobs not started because something they wait for failed.
    pub blocked: usize,
}

pub const LOGS_DIR: &str = "logs";

pub fn log_file(plan: &Plan, id: &str) -> PathBuf {
    plan.out
        .join(LOGS_DIR)
        .join(format!("{}.log", id.replace('/', "__")))
}

/// Runs every job not done yet, each as `program ARGS` in a process of its own, at most
/// `parallel` at once, in dependency order. A failed job stops only what waits for it.
/// Of the jobs ready to start, the scripted players' evaluations go first (short, and
/// every model's score is read beside them), then those of later waves (a finished
/// model's evaluation before the next training), so that an experiment cut short holds
/// whole results for the models it has. The jobs die with this process.
pub fn run_plan(
    plan: &Plan,
    command: &JobCommand,
    program: &Path,
    parallel: usize,
    unit_types: &UnitTypes,
    progress: &dyn Progress,
) -> anyhow::Result<RunSummary> {
    let n = plan.jobs.len();
    let mut state = vec![JobState::Waiting; n];
    let mut summary = RunSummary::default();
    for (i, s) in state.iter_mut().enumerate() {
        // Jobs whose inputs are still to come are judged when they could start.
        let inputs_ready = plan.jobs[i].after.is_empty();
        if inputs_ready && plan.is_done(i, unit_types)? {
            *s = JobState::Done;
            summary.skipped += 1;
            progress.inc(1);
        }
    }
    std::fs::create_dir_all(plan.out.join(LOGS_DIR))?;
    let mut jobs = Supervisor::new(program.to_path_buf(), JOB_POLL);
    let order = start_order(plan);
    loop {
        let mut started = false;
        for &i in &order {
            if jobs.running() >= parallel.max(1) {
                break;
            }
            if state[i] != JobState::Waiting {
                continue;
            }
            let after = &plan.jobs[i].after;
            if after.iter().any(|&a| state[a] == JobState::Failed) {
                state[i] = JobState::Failed;
                summary.blocked += 1;
                progress.inc(1);
                started = true;
                continue;
            }
            if !after.iter().all(|&a| state[a] == JobState::Done) {
                continue;
            }
            started = true;
            if plan.is_done(i, unit_types)? {
                state[i] = JobState::Done;
                summary.skipped += 1;
                progress.inc(1);
                continue;
            }
            let id = &plan.jobs[i].id;
            let args = command.args(plan, Some(id));
            jobs.spawn(i, args, &log_file(plan, id), LogFile::Replace)
                .with_context(|| format!("cannot start job {id}"))?;
            progress.set_message(id.clone());
            state[i] = JobState::Running;
        }
        if jobs.running() == 0 {
            if started {
                continue;
            }
            break;
        }
        let ended = jobs.next_ended(|| {}).expect("a job runs");
        progress.inc(1);
        let i = ended.key;
        if ended.succeeded() {
            state[i] = JobState::Done;
            summary.ran += 1;
        } else {
            state[i] = JobState::Failed;
            let id = plan.jobs[i].id.clone();
            summary.failed.push((id.clone(), log_file(plan, &id)));
        }
    }
    Ok(summary)
}

/// How often a running plan looks at its jobs.
const JOB_POLL: Duration = Duration::from_millis(100);

#[derive(Debug, Clone, Copy, PartialEq)]
enum JobState {
    Waiting,
    Running,
    Done,
    Failed,
}

/// The order in which ready jobs are considered: the scripted players' evaluations, then
/// later waves first, plan order within a wave.
fn start_order(plan: &Plan) -> Vec<usize> {
    let mut order: Vec<usize> = (0..plan.jobs.len()).collect();
    order.sort_by_key(|&i| {
        let job = &plan.jobs[i];
        let scripted = matches!(
            &job.kind,
            JobKind::Evaluate(EvaluateJob {
                subject: Subject::Scripted(_),
                ..
            })
        );
        (!scripted, std::cmp::Reverse(job.wave))
    });
    order
}

/// Writes the plan as job lines: `jobs.txt` (every job, in dependency order), one
/// `wave-K.txt` per dependency level (the jobs in one wave are independent), a SLURM
/// script that submits one job array per wave, each waiting for the one before, and a
/// GNU parallel script. Returns the files written.
pub fn emit_jobs(plan: &Plan, command: &JobCommand, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let dir = std::path::absolute(dir)?;
    let waves = plan.jobs.iter().map(|j| j.wave + 1).max().unwrap_or(0);
    let mut written = Vec::new();
    let mut write = |name: &str, text: String| -> anyhow::Result<()> {
        let path = dir.join(name);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
        written.push(path);
        Ok(())
    };
    let lines = |wave: Option<usize>| -> String {
        plan.jobs
            .iter()
            .filter(|j| wave.is_none_or(|w| j.wave == w))
            .map(|j| command.line(plan, Some(&j.id)) + "\n")
            .collect()
    };
    write("jobs.txt", lines(None))?;
    for wave in 0..waves {
        write(&format!("wave-{wave}.txt"), lines(Some(wave)))?;
    }
    let name = plan.experiment.name.get_ref();
    let mut slurm = format!(
        "#!/usr/bin/env bash
# Submits experiment {name} to SLURM: one job array per wave, each wave after the
# previous one succeeded. Each array task runs one line of its wave file.
# Put `skirmish` on PATH for the jobs; set sbatch options (partition, --gres=gpu:1,
# --time, ...) in SBATCH_OPTIONS or below. After a pre-emption or a time limit, submit
# this script again: finished jobs are skipped and interrupted trainings resume from
# their last checkpoint. Afterwards:
#   skirmish experiment {file} --out {out} --collect
set -euo pipefail
cd {dir}
previous=\"\"
",
        file = shell_quote(&plan.file.display().to_string()),
        out = shell_quote(&plan.out.display().to_string()),
        dir = shell_quote(&dir.display().to_string()),
    );
    for wave in 0..waves {
        let count = plan.jobs.iter().filter(|j| j.wave == wave).count();
        slurm += &format!(
            "previous=$(sbatch --parsable ${{SBATCH_OPTIONS:-}} --job-name={name}-wave{wave} \
             --array=1-{count} ${{previous:+--dependency=afterok:$previous}} \
             --output=slurm-{name}-wave{wave}-%a.log \
             --wrap='eval \"$(sed -n \"${{SLURM_ARRAY_TASK_ID}}p\" wave-{wave}.txt)\"')\n\
             echo \"wave {wave}: job array $previous ({count} jobs)\"\n"
        );
    }
    write("slurm.sh", slurm)?;
    let mut parallel = format!(
        "#!/usr/bin/env bash
# Runs experiment {name} with GNU parallel, wave after wave (JOBS at once, default 4).
# Put `skirmish` on PATH. Afterwards:
#   skirmish experiment {file} --out {out} --collect
set -euo pipefail
cd {dir}
",
        file = shell_quote(&plan.file.display().to_string()),
        out = shell_quote(&plan.out.display().to_string()),
        dir = shell_quote(&dir.display().to_string()),
    );
    for wave in 0..waves {
        parallel +=
            &format!("parallel --halt now,fail=1 --jobs \"${{JOBS:-4}}\" < wave-{wave}.txt\n");
    }
    write("parallel.sh", parallel)?;
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::plan::plan_of;

    #[test]
    fn scripted_players_then_finished_models_are_evaluated_before_the_next_training() {
        let text = r#"
name = "order"
[[run]]
name = "a"
scenarios = ["4m"]
steps = 100
replicates = 2
[[evaluation]]
name = "4m"
scenarios = ["4m"]
episodes = 10
players = ["na"]
"#;
        let plan = plan_of(text);
        let ids: Vec<&str> = start_order(&plan)
            .into_iter()
            .map(|i| plan.jobs[i].id.as_str())
            .collect();
        assert_eq!(
            ids,
            [
                "eval/4m/scripted/NA",
                "eval/4m/a/seed0",
                "eval/4m/a/seed1",
                "train/a/seed0",
                "train/a/seed1"
            ]
        );
    }
}
