//! Numbers that the README and the docs quote from committed results
//! folders, written by `wtln report --docs` and checked by a test, so that
//! a page cannot drift from its data.
//!
//! A quote is the text between `<!--wtln QUERY-->` and `<!--/wtln-->`
//! (invisible when the page is rendered); one written in inline code, a
//! backtick before it, is text about quotes and left alone. QUERY names a results folder,
//! relative to the repository's root (`results/team+results/team/dec_mcts`
//! adds the rows of an included folder, as `table --include` does), and
//! what to write from it:
//!
//! - blocks, a section of the folder's report: `table` (the main table),
//!   `intervals`, `paired`, `coverage`, `compute`, `speedups`,
//!   `coordination`, `distances`, `family` (a map family's table),
//!   `safety`, `run` (who made the rows);
//! - `value ROW STAT [n=N]` for one figure of a row: STAT is `reward`,
//!   `reward_std`, `fail`, `completion` (the paper's rule), `restricted`
//!   (failures at t_max), `runtime_ms`, `path_total` (m),
//!   `coverage_90_median` and `coverage_99_median` (s, Kaplan–Meier, as a
//!   family's table censors them), and against the
//!   paper's row: `reward_vs_paper` and `completion_vs_paper` (%, at one
//!   count), `speed_vs_paper` (its runtime over ours); without `n=`,
//!   every obstacle count pooled;
//! - `paired STAT ROW BASE [n=N]`: the paired difference ROW − BASE of
//!   `reward` or `restricted`, mean ± 95 % CI;
//! - `speedup ROW` (a team row): the single robot's restricted completion
//!   time over the team's, paired on the same maps;
//! - `collisions`, `episodes`, `min_clearance`, `min_robot_clearance`,
//!   `fallbacks`, `wall_s`, `commit`, `made_by` (each run's command,
//!   commit, machine, episodes and wall time).
//!
//! A team folder's rows are named `planner×k` in queries (`dec_mcts×3`).
//! A trailing `.D` sets the decimals of a number.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};

use super::{
    against_compute, completion_or_t_max, coverage_times, family, intervals, main_table,
    paired_differences, paired_differences_to_baseline, pairs_by_map, rows_of, run_section,
    safety_line, summarize, team, Summary,
};
use crate::episode::{EpisodeRecord, Outcome};
use crate::provenance::Provenance;
use crate::sweep::{self, SweepManifest};

const OPEN: &str = "<!--wtln ";
const OPEN_END: &str = "-->";
const CLOSE: &str = "<!--/wtln-->";

/// A results folder as the quotes read it: for a team folder, one row
/// per planner and team size.
struct Folder {
    manifest: SweepManifest,
    records: Vec<EpisodeRecord>,
    summaries: Vec<Summary>,
    /// The team folder as swept (`None` for a single-robot folder).
    teams: Option<(SweepManifest, Vec<EpisodeRecord>)>,
    provenance: Provenance,
}

impl Folder {
    /// Reads `spec` (`DIR[+INCLUDED…]`) under `root`.
    fn read(root: &Path, spec: &str) -> anyhow::Result<Self> {
        let mut dirs = spec.split('+');
        let dir = root.join(dirs.next().unwrap_or_default());
        let manifest = sweep::read_manifest(&dir)?
            .with_context(|| format!("{} holds no sweep (no sweep.json)", dir.display()))?;
        let included: Vec<PathBuf> = dirs.map(|d| root.join(d)).collect();
        let (manifest, records, _) =
            sweep::with_included(&manifest, sweep::read_episodes(&dir)?, &included)?;
        let provenance = Provenance::read(&dir)?;
        let (flat, flat_records, teams) = if team::is_team_sweep(&manifest) {
            let (flat, flat_records) = team::rows_per_team(&manifest, &records);
            (flat, flat_records, Some((manifest, records)))
        } else {
            (manifest, records, None)
        };
        Ok(Self {
            summaries: summarize(&flat, &flat_records),
            manifest: flat,
            records: flat_records,
            teams,
            provenance,
        })
    }

    fn t_max_s(&self) -> f64 {
        super::time_limit_s(&self.manifest, &self.records)
    }

    /// The folder as swept: its team rows, or its rows.
    fn swept(&self) -> (&SweepManifest, &[EpisodeRecord]) {
        match &self.teams {
            Some((m, r)) => (m, r),
            None => (&self.manifest, &self.records),
        }
    }

    /// The name of a row in this folder from a query's `planner×k`.
    fn row(&self, name: &str) -> anyhow::Result<String> {
        let row = match name.split_once('×') {
            Some((p, k)) => team::team_row(p, k.parse().context("a team size after ×")?),
            None => name.to_string(),
        };
        if !self.manifest.planners.contains(&row) {
            bail!("no row {row:?} (rows: {:?})", self.manifest.planners);
        }
        Ok(row)
    }
}

/// One block of a folder's report, as the report writes it.
/// `channels` picks the rows of the `channel` block: those under the
/// channels named (`perfect` for the perfect channel), or every row.
fn block(folder: &Folder, what: &str, channels: &[&str]) -> anyhow::Result<String> {
    let (m, r, s) = (&folder.manifest, &folder.records, &folder.summaries);
    let (swept, swept_records) = folder.swept();
    let mut t = String::new();
    match what {
        "table" => main_table(&mut t, m, s),
        "intervals" => intervals(&mut t, m, s),
        "paired" => paired_differences_to_baseline(&mut t, m, r),
        "coverage" => coverage_times(&mut t, m, s),
        "compute" => against_compute(&mut t, m, r),
        "safety" => safety_line(&mut t, r),
        "run" => run_section(&mut t, swept, &folder.provenance),
        "speedups" => team::team_speedups(&mut t, swept, swept_records),
        "coordination" => team::coordination_gains(&mut t, swept, swept_records),
        "distances" => team::distance_table(&mut t, swept, swept_records),
        "family" => family::family_table(&mut t, swept, swept_records),
        "channel" => super::comms::channel_tables(&mut t, swept, swept_records, channels),
        _ => bail!("unknown quote {what:?}"),
    }
    // The page has its own headings.
    let body: Vec<&str> = t.lines().filter(|l| !l.starts_with('#')).collect();
    let body = body.join("\n");
    if body.trim().is_empty() {
        bail!("the folder's report has no {what} section");
    }
    Ok(format!("\n{}\n", body.trim()))
}

/// The decimals of a query (`.D` as its last word) or `default`.
fn decimals(words: &mut Vec<&str>, default: usize) -> anyhow::Result<usize> {
    match words.last().and_then(|w| w.strip_prefix('.')) {
        Some(d) => {
            let d = d.parse().with_context(|| format!("bad decimals .{d}"))?;
            words.pop();
            Ok(d)
        }
        None => Ok(default),
    }
}

/// The obstacle count of a query (`n=N` as its last word), if any.
fn count(words: &mut Vec<&str>) -> anyhow::Result<Option<usize>> {
    match words.last().and_then(|w| w.strip_prefix("n=")) {
        Some(n) => {
            let n = n
                .parse()
                .with_context(|| format!("bad obstacle count n={n}"))?;
            words.pop();
            Ok(Some(n))
        }
        None => Ok(None),
    }
}

/// The paper's row that `row` reproduces and the index of obstacle count `n` in it.
fn paper_row(row: &str, n: Option<usize>) -> anyhow::Result<(&'static super::PublishedRow, usize)> {
    let paper = super::published(row).with_context(|| format!("the paper has no row {row}"))?;
    let n = n.context("a comparison with the paper needs n=1, 2 or 3")?;
    if !(1..=3).contains(&n) {
        bail!("the paper has no obstacle count {n}");
    }
    Ok((paper, n - 1))
}

/// A figure of a folder: `value`, `paired`, `speedup` or a safety or run figure.
fn figure(folder: &Folder, words: &[&str]) -> anyhow::Result<String> {
    let mut words = words.to_vec();
    let t_max = folder.t_max_s();
    let records = &folder.records;
    let restricted = move |r: &EpisodeRecord| Some(completion_or_t_max(r, t_max));
    let reward = |r: &EpisodeRecord| Some(r.reward);
    match words.first().copied() {
        Some("value") => {
            let d = decimals(&mut words, 1)?;
            let n = count(&mut words)?;
            let [_, row, stat] = words[..] else {
                bail!("expected `value ROW STAT [n=N]`");
            };
            let row = folder.row(row)?;
            let rows = rows_of(records, &row, 1, n);
            if rows.is_empty() {
                bail!("row {row} has no episodes at n={n:?}");
            }
            let mean = |f: &dyn Fn(&EpisodeRecord) -> f64| {
                rows.iter().map(|r| f(r)).sum::<f64>() / rows.len() as f64
            };
            let v = match stat {
                "reward" => mean(&|r| r.reward),
                "reward_std" => {
                    super::mean_std_ci(&rows.iter().map(|r| r.reward).collect::<Vec<_>>()).1
                }
                "fail" => super::failure_pct(&rows),
                "completion" => {
                    let t: Vec<f64> = rows
                        .iter()
                        .filter_map(|r| r.outcome.completion_time_s())
                        .collect();
                    t.iter().sum::<f64>() / t.len() as f64
                }
                "restricted" => mean(&|r| completion_or_t_max(r, t_max)),
                "runtime_ms" => 1e3 * super::mean_call_runtime_s(&rows),
                "path_total" => super::distances(&rows).total_m,
                "coverage_90_median" | "coverage_99_median" => {
                    let level = usize::from(stat == "coverage_99_median");
                    family::median_time_s(&rows, level, family::family_horizon_s(records))
                        .with_context(|| {
                            format!("fewer than half of row {row}'s episodes reached the level")
                        })?
                }
                "reward_vs_paper" => {
                    let (paper, i) = paper_row(&row, n)?;
                    100.0 * (mean(&|r| r.reward) / paper.reward_mean[i] - 1.0)
                }
                "completion_vs_paper" => {
                    let (paper, i) = paper_row(&row, n)?;
                    let t: Vec<f64> = rows
                        .iter()
                        .filter_map(|r| r.outcome.completion_time_s())
                        .collect();
                    100.0
                        * (t.iter().sum::<f64>() / t.len() as f64 / paper.completion_time_s[i]
                            - 1.0)
                }
                "speed_vs_paper" => {
                    let (paper, _) = paper_row(&row, Some(1))?;
                    paper.runtime_s / super::mean_call_runtime_s(&rows)
                }
                _ => bail!("unknown statistic {stat:?}"),
            };
            if stat.ends_with("_vs_paper") && stat != "speed_vs_paper" {
                Ok(format!("{v:+.d$}"))
            } else {
                Ok(format!("{v:.d$}"))
            }
        }
        Some("paired") => {
            let d = decimals(&mut words, 1)?;
            let n = count(&mut words)?;
            let [_, stat, row, base] = words[..] else {
                bail!("expected `paired STAT ROW BASE [n=N]`");
            };
            let (row, base) = (folder.row(row)?, folder.row(base)?);
            let diffs = match stat {
                "reward" => paired_differences(records, (&row, 1), (&base, 1), n, reward),
                "restricted" => paired_differences(records, (&row, 1), (&base, 1), n, restricted),
                _ => bail!("unknown paired statistic {stat:?}"),
            };
            if diffs.is_empty() {
                bail!("{row} and {base} share no map");
            }
            let (m, _, ci) = super::mean_std_ci(&diffs);
            Ok(format!("{m:+.d$} ± {ci:.d$}"))
        }
        Some("speedup") => {
            let d = decimals(&mut words, 2)?;
            let [_, row] = words[..] else {
                bail!("expected `speedup ROW`");
            };
            let (p, k) = row.split_once('×').context("a team row: planner×k")?;
            let k: usize = k.parse().context("a team size after ×")?;
            let (_, swept) = folder.swept();
            let pairs = pairs_by_map(swept, (p, 1), (p, k), None, restricted);
            if pairs.is_empty() {
                bail!("no single-robot rows of {p} to pair with");
            }
            let (single, team): (f64, f64) = pairs
                .iter()
                .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
            Ok(format!("{:.d$}", single / team))
        }
        Some(stat) => {
            let d = decimals(&mut words, 3)?;
            if words.len() != 1 {
                bail!("unknown quote {:?}", words.join(" "));
            }
            let runs = &folder.provenance.runs;
            Ok(match stat {
                "collisions" => records
                    .iter()
                    .filter(|r| r.outcome == Outcome::Collided)
                    .count()
                    .to_string(),
                "episodes" => records.len().to_string(),
                "fallbacks" => records
                    .iter()
                    .map(|r| r.mpc_fallbacks)
                    .sum::<usize>()
                    .to_string(),
                "min_clearance" => {
                    let c = records
                        .iter()
                        .map(|r| r.min_clearance_m)
                        .fold(f64::INFINITY, f64::min);
                    format!("{c:.d$}")
                }
                "min_robot_clearance" => {
                    let c = records
                        .iter()
                        .filter_map(|r| r.min_robot_clearance_m)
                        .reduce(f64::min);
                    format!("{:.d$}", c.context("no team rows")?)
                }
                "wall_s" => format!("{:.1}", folder.provenance.wall_s()),
                "made_by" => {
                    let runs: Vec<String> = runs
                        .iter()
                        .map(|r| {
                            format!(
                                "`{}` at commit {} on {} ({} threads): {} episodes in {:.1} s",
                                r.command, r.commit, r.cpu, r.threads, r.episodes, r.wall_s
                            )
                        })
                        .collect();
                    runs.join("; ")
                }
                "commit" => {
                    let commits: Vec<&str> = runs.iter().map(|r| r.commit.as_str()).collect();
                    commits.join(", ")
                }
                _ => bail!("unknown quote {stat:?}"),
            })
        }
        None => bail!("an empty quote"),
    }
}

/// The figures of a folder that are one word (the other one-word queries are blocks).
const FIGURES: [&str; 8] = [
    "collisions",
    "episodes",
    "fallbacks",
    "min_clearance",
    "min_robot_clearance",
    "wall_s",
    "commit",
    "made_by",
];

/// What a query writes, from the folders under `root` (read once each).
fn answer(
    root: &Path,
    query: &str,
    folders: &mut HashMap<String, Folder>,
) -> anyhow::Result<String> {
    let words: Vec<&str> = query.split_whitespace().collect();
    let Some((&spec, what)) = words.split_first() else {
        bail!("an empty quote");
    };
    if !folders.contains_key(spec) {
        folders.insert(spec.to_string(), Folder::read(root, spec)?);
    }
    let folder = &folders[spec];
    match what {
        ["channel", channels @ ..] => block(folder, "channel", channels),
        [one] if !FIGURES.contains(one) => block(folder, one, &[]),
        _ => figure(folder, what),
    }
}

/// `text` with every quote rewritten from the folders under `root`;
/// errors name the page (`page`), the line and the query.
pub fn render(text: &str, root: &Path, page: &str) -> anyhow::Result<String> {
    let mut folders = HashMap::new();
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find(OPEN) {
        // Written in inline code (`<!--wtln …`), it is text about quotes.
        if rest[..start].ends_with('`') {
            let skip = start + OPEN.len();
            out.push_str(&rest[..skip]);
            rest = &rest[skip..];
            continue;
        }
        let line = text[..text.len() - rest.len() + start]
            .matches('\n')
            .count()
            + 1;
        let after = &rest[start + OPEN.len()..];
        let end = after.find(OPEN_END).with_context(|| {
            format!("{page}:{line}: a quote is opened but its query not closed with -->")
        })?;
        let query = &after[..end];
        let body = &after[end + OPEN_END.len()..];
        let close = body
            .find(CLOSE)
            .with_context(|| format!("{page}:{line}: quote `{query}` has no {CLOSE}"))?;
        let value = answer(root, query, &mut folders)
            .with_context(|| format!("{page}:{line}: quote `{}`", query.trim()))?;
        let _ = write!(
            out,
            "{}{OPEN}{query}{OPEN_END}{value}{CLOSE}",
            &rest[..start]
        );
        rest = &body[close + CLOSE.len()..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_outside_quotes_is_kept_and_a_broken_quote_names_its_line() {
        let root = Path::new("/nonexistent");
        assert_eq!(
            render("no quotes\nhere", root, "p.md").unwrap(),
            "no quotes\nhere"
        );
        let e = render("a\nb <!--wtln results table-->", root, "p.md").unwrap_err();
        assert!(
            format!("{e:#}").contains("p.md:2: quote `results table` has no <!--/wtln-->"),
            "{e:#}"
        );
        let e = render("<!--wtln nowhere table-->x<!--/wtln-->", root, "p.md").unwrap_err();
        assert!(format!("{e:#}").contains("holds no sweep"), "{e:#}");
    }
}
