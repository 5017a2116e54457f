//! Many runs on one machine: `jobs` at a time, all sharing one pool of the cores. Used by
//! `run-all` and `reproduce`.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use anyhow::Result;

use crate::config::Preset;
use crate::outputs::RunOutcome;

/// How the batch was spread over the machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Spread {
    /// Runs at the same time.
    pub jobs: usize,
    /// Threads of the shared pool (the cores).
    pub threads: usize,
}

/// Runs `run(k)` for k in 0..count, `jobs` at a time (default: one per core), calling
/// `done(k, outcome)` as each ends. Starts no new run once `stop()` is true or a run failed;
/// returns the first error, else each run's outcome (`None`: never started).
pub fn run_batch(
    count: usize,
    jobs: Option<usize>,
    stop: &(dyn Fn() -> bool + Sync),
    run: &(dyn Fn(usize) -> Result<RunOutcome> + Sync),
    done: &(dyn Fn(usize, &RunOutcome) + Sync),
) -> Result<(Vec<Option<RunOutcome>>, Spread)> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = jobs.unwrap_or(threads).clamp(1, count.max(1));
    // One pool of all the cores, shared by the runs in progress: each run's parallel loops
    // split across whatever threads are free, so every core stays busy until the last run ends
    // (with a pool per run, a core sat idle through the last run). A thread waiting inside one
    // run may work on another's meanwhile, so a run's own start-to-end time depends on what ran
    // beside it; its CG iterations are the cost that does not.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let slots: Vec<Mutex<Option<Result<RunOutcome>>>> = (0..count).map(|_| Mutex::new(None)).collect();
    let worker = || loop {
        let k = next.fetch_add(1, Ordering::SeqCst);
        if k >= count || stop() || failed.load(Ordering::SeqCst) {
            return;
        }
        let outcome = pool.install(|| run(k));
        match &outcome {
            Ok(o) => done(k, o),
            Err(_) => failed.store(true, Ordering::SeqCst),
        }
        *slots[k].lock().expect("not poisoned") = Some(outcome);
    };
    if jobs == 1 {
        worker();
    } else {
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..jobs).map(|_| scope.spawn(worker)).collect();
            for h in handles {
                h.join().expect("a batch worker panicked");
            }
        });
    }
    let mut outcomes = Vec::with_capacity(count);
    for slot in slots {
        outcomes.push(slot.into_inner().expect("not poisoned").transpose()?);
    }
    Ok((outcomes, Spread { jobs, threads }))
}

/// `presets` grouped into the runs they describe ([`super::run::same_run`]: the same scene and
/// record cadence), each group in the order of its first member and its members in theirs. One
/// simulation serves a group: the seed's four families share their baseline (A3 = B2 = C2 =
/// D2), so the 16 schemes are 13 runs.
pub fn same_run_groups(presets: &[&Preset]) -> Vec<Vec<usize>> {
    let keys: Vec<_> = presets.iter().map(|p| (p.to_config(), p.record_every())).collect();
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for k in 0..presets.len() {
        match groups.iter_mut().find(|g| keys[g[0]] == keys[k]) {
            Some(g) => g.push(k),
            None => groups.push(vec![k]),
        }
    }
    groups
}

/// Names of a group's members joined with " = ", for messages.
pub fn group_names(presets: &[&Preset], group: &[usize]) -> String {
    group.iter().map(|&k| presets[k].name.as_str()).collect::<Vec<_>>().join(" = ")
}
