//! `point-bench`: the POINT benchmark runner and the schedule DSL tools.
//!
//! With no arguments it runs the `dev` split offline for `ours` (with the
//! `oracle` and `rules` interpreters), the specialized baselines and the five
//! single-planner ablations, prints Table 1 and Table 2 and writes the
//! output directory.

use clap::{Args, Parser, Subcommand};
use miette::{IntoDiagnostic, Result, miette};
use point_bench::dataset::{self, Split};
use point_bench::latency::Latency;
use point_bench::method::{LlmSpec, Method};
use point_bench::report;
use point_bench::runner::{self, Filter, RunConfig};
use std::path::PathBuf;
use std::process::ExitCode;

mod dsl_cli;
mod import_cli;
mod interpret_cli;

#[derive(Parser, Debug)]
#[command(
    name = "point-bench",
    version,
    about = "The POINT benchmark: instruction-driven driving, scheduled over verifiable planners",
    long_about = "Runs the POINT-style benchmark (instruction x scenario x start-lane pairs) for point's \
                  scheduling method and its baselines, in closed loop, and reports nuPlan-style metrics, \
                  instruction realization and intent recognition.\n\nWith no subcommand it runs `run` with \
                  its defaults: the test split, offline."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    run: RunArgs,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the benchmark (the default).
    Run(Box<RunArgs>),
    /// Check a schedule (.dsl text or .json); exit 0 when clean, 1 on errors.
    Check {
        /// The schedule file.
        file: PathBuf,
        /// A scenario file giving the scene context (lanes, limit, POIs, horizon).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Output format.
        #[arg(long, value_enum, default_value = "text")]
        format: dsl_cli::OutputFormat,
    },
    /// Pretty-print a schedule in its own format.
    Fmt {
        /// The schedule file.
        file: PathBuf,
    },
    /// Print the schedule JSON Schema (strict dialect, for structured output).
    Schema,
    /// Interpret instructions from a JSONL file with any backend; write predicted behaviours and schedules.
    Interpret(interpret_cli::InterpretArgs),
    /// Convert a CommonRoad (.xml), nuPlan (.db) or Argoverse 2 (.parquet) file into a native scenario.
    Import {
        /// The format: commonroad, nuplan, av2 (or native).
        format: String,
        /// The file.
        path: PathBuf,
        /// The scenario file to write.
        #[arg(short = 'o', long)]
        out: PathBuf,
        #[command(flatten)]
        opts: import_cli::ImportOptions,
    },
    /// Print a file's lanes, agents by type, duration, ego source and speed-limit source (any format).
    Inspect {
        /// The file: native .json, CommonRoad .xml, nuPlan .db or Argoverse 2 .parquet.
        file: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value = "text")]
        format: import_cli::InspectFormat,
        /// The input format, when the extension does not tell.
        #[arg(long)]
        input_format: Option<String>,
        /// Print a CommonRoad file as written (its own points and time steps) as JSON.
        #[arg(long)]
        raw: bool,
        #[command(flatten)]
        opts: import_cli::ImportOptions,
    },
    /// Join the output directories of `run --shard` parts (or any runs of one dataset) into one.
    Merge {
        /// The directories to join.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where to write the joined results, summary and tables.
        #[arg(long)]
        out: PathBuf,
    },
    /// Replay the instruction variants (paraphrase, ambiguity, noise, misleading) on exactly their base lines' pairs; write robustness.json and Table 3.
    Robustness(Box<RobustnessArgs>),
    /// Perturb instructions with the noise perturber (typos, casing, punctuation, fillers, speech-recognition slips): JSONL in, the same lines with the text field perturbed out.
    Perturb {
        /// Input JSONL (e.g. `interpret` input lines or instructions.jsonl lines).
        #[arg(long)]
        input: PathBuf,
        /// Output JSONL.
        #[arg(long)]
        out: PathBuf,
        /// The field holding the text.
        #[arg(long, default_value = "instruction")]
        field: String,
        /// Severity: low (0.1), high (0.25) or a number in [0, 1], the per-word edit probability.
        #[arg(long, default_value = "low")]
        severity: String,
        /// Seed; line k is perturbed with splitmix64(seed ^ k).
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Dataset maintenance: regenerate or verify the committed files.
    Dataset {
        #[command(subcommand)]
        action: DatasetAction,
        /// Dataset directory (default: $POINT_DATA, else the installed or repository copy; see README).
        #[arg(long)]
        data: Option<PathBuf>,
    },
}

#[derive(Subcommand, Debug)]
enum DatasetAction {
    /// Rewrite scenarios, pairs and splits from the generator.
    Regenerate,
    /// Check that regeneration reproduces the committed files byte for byte (noise.jsonl included).
    Verify,
    /// Rewrite noise.jsonl, the perturbed variants of the paraphrased lines, from variants.jsonl.
    Noise,
}

#[derive(Args, Debug, Clone)]
struct RunArgs {
    /// Split: test (held-out instructions, the default), tune, dev (tune and test), smoke (CI, from tune) or real.
    #[arg(long, default_value = "test")]
    split: String,
    /// Comma-separated methods: ours, ours:no-context, single:<planner> (or single:*), idm, pdm-closed, log-replay, dilu+, dilu++, mode1, diffusion-es-style. ours, single:*, dilu+, dilu++ and mode1 run above the safety layer; idm, pdm-closed, log-replay and diffusion-es-style run without it, or with it as <name>+safety.
    #[arg(long, default_value = "ours,idm,pdm-closed,log-replay,single:*")]
    methods: String,
    /// Interpreter backends for LLM-based methods, comma-separated: oracle, rules, local,
    /// an http(s):// base URL of an OpenAI-compatible server (needs --model; API key from
    /// POINT_LLM_API_KEY if set), record:FILE@TARGET (answers from TARGET = local or a URL and
    /// appends every exchange to the JSONL cache FILE), replay:FILE[@TARGET] (answers from FILE
    /// only; without @TARGET it replays the one model FILE holds), reply:FILE (answers every
    /// request with the bytes of FILE, as if a model had said them: a hand-written schedule
    /// through the LLM pipeline).
    #[arg(long, default_value = "oracle,rules", verbatim_doc_comment)]
    llm: String,
    /// Model name for URL backends (also picks among the models a replay:FILE holds).
    #[arg(long)]
    model: Option<String>,
    /// Limit on one HTTP request to an LLM server, from connecting to the last body byte, in
    /// seconds (default 120 for URLs, 600 for local). Each of the up to 4 tries of a call gets
    /// its own; a server that trickles its answer is cut off too.
    #[arg(long, value_name = "SECONDS", value_parser = point_bench::backends::parse_request_timeout)]
    request_timeout: Option<std::time::Duration>,
    /// Also run the `ours` no-context ablation.
    #[arg(long)]
    no_context: bool,
    /// Worker threads (default: the number of cores).
    #[arg(short = 'j', long)]
    jobs: Option<usize>,
    /// Run at most this many pairs.
    #[arg(long)]
    limit: Option<usize>,
    /// Pair filter, repeatable: intent=X, density=X, road=X, class=X, scenario=X, lanes=N, or a bare tag.
    #[arg(long)]
    filter: Vec<String>,
    /// Seed recorded with the results.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Modelled LLM latencies, comma-separated; more than one adds a latency table. Each is
    /// seconds (e.g. 0,0.5,1,2,4,8), `measured` (the interpreter's measured latency, the
    /// recorded one under replay), `lognormal:MU:SIGMA` (ln t ~ N(MU, SIGMA^2), median e^MU s)
    /// or `normal:MEAN:SD` (clipped at 0), sampled per pair from --seed.
    #[arg(long, default_value = "0", verbatim_doc_comment)]
    latency: String,
    /// Output directory.
    #[arg(long, default_value = "point-out")]
    out: PathBuf,
    /// Dataset directory (default: $POINT_DATA, else the installed or repository copy; see README).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
    /// The folder of CommonRoad recordings the `real` split is built from (default: $POINT_REAL_DATA, else ../shared/data/commonroad beside the repository).
    #[arg(long)]
    real_data: Option<PathBuf>,
    /// Run one pair on your own file instead of a split: a native, CommonRoad (.xml), nuPlan (.db) or Argoverse 2 (.parquet) scenario. Needs --instruction.
    #[arg(long, requires = "instruction")]
    scenario: Option<PathBuf>,
    /// The instruction of the --scenario pair.
    #[arg(long, requires = "scenario")]
    instruction: Option<String>,
    /// Intents to judge the --scenario pair against, comma-separated (change_left, change_right, pull_over, accelerate, decelerate, stop, overtake, keep_lane); without them it is not judged.
    #[arg(long)]
    intent: Option<String>,
    /// A stated target speed of the --scenario pair (m/s).
    #[arg(long)]
    target_speed: Option<f64>,
    /// A named place of the --scenario pair (a point of interest of the scenario).
    #[arg(long)]
    place: Option<String>,
    /// Take this recorded vehicle of the --scenario file as the ego.
    #[arg(long)]
    ego_agent: Option<u32>,
    /// Run only part i of N of the selected pairs (deterministic, for Slurm-style arrays); join the output directories with `point-bench merge`.
    #[arg(long, value_name = "i/N")]
    shard: Option<String>,
}

/// `point-bench robustness`: a robustness replay. It shares the run store
/// and resume of `run`: variant runs and base runs go to the same
/// `results.jsonl`.
#[derive(Args, Debug, Clone)]
struct RobustnessArgs {
    /// Split whose base lines are replayed (the variants are of test lines).
    #[arg(long, default_value = "test")]
    split: String,
    /// Comma-separated methods (those that read the text: ours, ours:no-context, dilu+, dilu++, mode1, diffusion-es-style).
    #[arg(long, default_value = "ours,dilu+,dilu++,mode1")]
    methods: String,
    /// Interpreter backends, as for `run --llm`; oracle reads the labels, so it is the control row.
    #[arg(long, default_value = "rules,oracle")]
    llm: String,
    /// Model name for URL backends (also picks among the models a replay:FILE holds).
    #[arg(long)]
    model: Option<String>,
    /// Limit on one HTTP request to an LLM server, in seconds, as for `run --request-timeout`.
    #[arg(long, value_name = "SECONDS", value_parser = point_bench::backends::parse_request_timeout)]
    request_timeout: Option<std::time::Duration>,
    /// Families, comma-separated: paraphrase, ambiguity, noise, misleading, or all.
    #[arg(long, default_value = "all")]
    families: String,
    /// Worker threads (default: the number of cores).
    #[arg(short = 'j', long)]
    jobs: Option<usize>,
    /// Replay at most this many base pairs (each with all its variants).
    #[arg(long)]
    limit: Option<usize>,
    /// Pair filter, repeatable, as for `run --filter`.
    #[arg(long)]
    filter: Vec<String>,
    /// Seed recorded with the results.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Modelled LLM latencies, as for `run --latency`.
    #[arg(long, default_value = "0")]
    latency: String,
    /// Output directory.
    #[arg(long, default_value = "point-out-robustness")]
    out: PathBuf,
    /// Dataset directory (default: $POINT_DATA, else the installed or repository copy; see README).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Hide the progress bar.
    #[arg(long)]
    quiet: bool,
}

fn robustness(args: RobustnessArgs) -> Result<ExitCode> {
    let methods = Method::parse_list(&args.methods).map_err(|e| miette!("--methods: {e}"))?;
    if let Some(m) = methods.iter().find(|m| !m.uses_llm()) {
        return Err(miette!(
            "--methods: {m} does not read the instruction, so its variants would replay its base runs; choose among ours, ours:no-context, dilu+, dilu++, mode1, diffusion-es-style"
        ));
    }
    let families = dataset::variants::Family::parse_list(&args.families)
        .map_err(|e| miette!("--families: {e}"))?;
    let cfg = RunConfig {
        data_dir: dataset::location::data_dir(args.data.as_deref()).into_diagnostic()?,
        split: parse_split(&args.split)?,
        methods,
        llms: LlmSpec::parse_list(&args.llm).map_err(|e| miette!("--llm: {e}"))?,
        model: args.model.clone(),
        jobs: args
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
        limit: None,
        filters: args
            .filter
            .iter()
            .map(|f| Filter::parse(f).map_err(|e| miette!("--filter: {e}")))
            .collect::<Result<Vec<_>>>()?,
        seed: args.seed,
        latencies: Latency::parse_list(&args.latency).map_err(|e| miette!("--latency: {e}"))?,
        out_dir: args.out.clone(),
        progress: !args.quiet,
        real_data: None,
        user: None,
        shard: None,
        cancel: cancel_on_signals(),
        variants: Some(families),
        variant_limit: args.limit,
        request_timeout: args.request_timeout,
    };
    let outcome = match runner::run(&cfg) {
        Err(e @ runner::BenchError::Cancelled { .. }) => {
            eprintln!("point-bench: {e}");
            return Ok(ExitCode::from(130));
        }
        r => r.into_diagnostic()?,
    };
    let r = outcome
        .robustness
        .as_ref()
        .ok_or_else(|| miette!("no robustness figures were written"))?;
    println!(
        "## Table 3: instruction robustness\n\n{}",
        point_bench::robustness::table3(r)
    );
    if outcome.resumed > 0 {
        println!(
            "({} runs resumed from {})",
            outcome.resumed,
            args.out.join("results.jsonl").display()
        );
    }
    println!(
        "Wrote {}/{{results.jsonl,robustness.json,summary.json,table.md,table.csv}}",
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// `point-bench perturb`.
fn perturb_file(
    input: &std::path::Path,
    out: &std::path::Path,
    field: &str,
    severity: &str,
    seed: u64,
) -> Result<ExitCode> {
    use point_bench::perturb;
    let sev = match severity {
        "low" => perturb::SEVERITY_LOW,
        "high" => perturb::SEVERITY_HIGH,
        x => x
            .parse::<f64>()
            .ok()
            .filter(|v| (0.0..=1.0).contains(v))
            .ok_or_else(|| miette!("--severity: `{x}` is not low, high or a number in [0, 1]"))?,
    };
    let text = std::fs::read_to_string(input)
        .into_diagnostic()
        .map_err(|e| miette!("{}: {e}", input.display()))?;
    let mut written = String::new();
    for (k, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let mut v: serde_json::Value = serde_json::from_str(line)
            .map_err(|e| miette!("{}:{}: {e}", input.display(), k + 1))?;
        let Some(t) = v.get(field).and_then(serde_json::Value::as_str) else {
            return Err(miette!(
                "{}:{}: no string field `{field}` (choose it with --field)",
                input.display(),
                k + 1
            ));
        };
        let noisy = perturb::perturb(t, dataset::seed::splitmix64(seed ^ k as u64), sev);
        v[field] = serde_json::Value::String(noisy);
        written.push_str(&v.to_string());
        written.push('\n');
    }
    std::fs::write(out, written)
        .into_diagnostic()
        .map_err(|e| miette!("{}: {e}", out.display()))?;
    Ok(ExitCode::SUCCESS)
}

fn parse_split(s: &str) -> Result<Split> {
    Split::ALL
        .into_iter()
        .find(|x| x.as_str() == s)
        .ok_or_else(|| miette!("unknown split `{s}`; expected test, tune, dev, smoke or real"))
}

/// The cancellation token of this invocation, set by SIGINT or SIGTERM
/// (Ctrl-C): runs under way finish and are kept, no new run starts. A
/// second signal exits at once with 130.
fn cancel_on_signals() -> point_bench::cancel::Cancel {
    let cancel = point_bench::cancel::Cancel::new();
    let token = cancel.clone();
    let handler = ctrlc::set_handler(move || {
        if token.is_cancelled() {
            std::process::exit(130);
        }
        eprintln!(
            "\npoint-bench: interrupted; finishing the runs under way (Ctrl-C again to quit now)"
        );
        token.cancel();
    });
    if let Err(e) = handler {
        eprintln!("warning: Ctrl-C will not stop point-bench cleanly: {e}");
    }
    cancel
}

fn run(args: RunArgs) -> Result<ExitCode> {
    let mut methods = Method::parse_list(&args.methods).map_err(|e| miette!("--methods: {e}"))?;
    if args.no_context && !methods.contains(&Method::Ours { context: false }) {
        methods.push(Method::Ours { context: false });
    }
    let llms = LlmSpec::parse_list(&args.llm).map_err(|e| miette!("--llm: {e}"))?;
    let latencies = Latency::parse_list(&args.latency).map_err(|e| miette!("--latency: {e}"))?;
    let filters = args
        .filter
        .iter()
        .map(|f| Filter::parse(f).map_err(|e| miette!("--filter: {e}")))
        .collect::<Result<Vec<_>>>()?;
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let cfg = RunConfig {
        data_dir: dataset::location::data_dir(args.data.as_deref()).into_diagnostic()?,
        split: parse_split(&args.split)?,
        methods,
        llms,
        model: args.model.clone(),
        jobs,
        limit: args.limit,
        filters,
        seed: args.seed,
        latencies,
        out_dir: args.out.clone(),
        progress: !args.quiet,
        real_data: args.real_data.clone(),
        cancel: cancel_on_signals(),
        variants: None,
        variant_limit: None,
        request_timeout: args.request_timeout,
        shard: args
            .shard
            .as_deref()
            .map(runner::Shard::parse)
            .transpose()
            .map_err(|e| miette!("--shard: {e}"))?,
        user: match (&args.scenario, &args.instruction) {
            (Some(path), Some(text)) => Some((
                path.clone(),
                point_bench::dataset::user::UserPair {
                    instruction: text.clone(),
                    intents: point_bench::dataset::user::parse_intents(
                        args.intent.as_deref().unwrap_or(""),
                    )
                    .map_err(|e| miette!("--intent: {e}"))?,
                    target_speed_mps: args.target_speed,
                    place: args.place.clone(),
                    ego_agent: args.ego_agent,
                },
            )),
            _ => None,
        },
    };
    let cfg_user_unjudged = cfg.user.as_ref().is_some_and(|(_, u)| u.intents.is_empty());
    let outcome = match runner::run(&cfg) {
        Err(e @ runner::BenchError::Cancelled { .. }) => {
            eprintln!("point-bench: {e}");
            return Ok(ExitCode::from(130));
        }
        r => r.into_diagnostic()?,
    };
    let s = &outcome.summary;
    if cfg_user_unjudged {
        println!(
            "(one pair from {}, not judged: REA and intent need --intent; the metrics and the interpreted intents are in results.jsonl)\n",
            args.scenario
                .as_deref()
                .map_or(String::new(), |p| p.display().to_string())
        );
    }
    println!("## Table 1: methods\n\n{}", report::table1(s));
    println!("## Table 2: ablations\n\n{}", report::table2(s));
    println!("## Timing\n\n{}", report::timing(&s.timing));
    if outcome.resumed > 0 {
        println!(
            "({} runs resumed from {})",
            outcome.resumed,
            args.out.join("results.jsonl").display()
        );
    }
    println!(
        "Wrote {}/{{results.jsonl,summary.json,table.md,table.csv}}",
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

fn main() -> Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        None => run(cli.run),
        Some(Command::Run(args)) => run(*args),
        Some(Command::Robustness(args)) => robustness(*args),
        Some(Command::Check {
            file,
            scenario,
            format,
        }) => dsl_cli::check(&file, scenario.as_deref(), format),
        Some(Command::Interpret(args)) => interpret_cli::interpret(args),
        Some(Command::Fmt { file }) => dsl_cli::fmt(&file).map(|()| ExitCode::SUCCESS),
        Some(Command::Schema) => {
            use std::io::Write;
            // A closed pipe (`| head`) is not an error worth a panic.
            let _ = writeln!(std::io::stdout().lock(), "{}", dsl_cli::schema());
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Import {
            format,
            path,
            out,
            opts,
        }) => import_cli::import(&format, &path, &out, &opts),
        Some(Command::Inspect {
            file,
            format,
            input_format,
            raw,
            opts,
        }) => import_cli::inspect(&file, input_format.as_deref(), format, raw, &opts),
        Some(Command::Merge { dirs, out }) => {
            let outcome = runner::merge(&dirs, &out).into_diagnostic()?;
            println!(
                "## Table 1: methods\n\n{}",
                report::table1(&outcome.summary)
            );
            println!(
                "Merged {} runs from {} directories into {}/{{results.jsonl,summary.json,table.md,table.csv}}",
                outcome.records.len(),
                dirs.len(),
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Some(Command::Perturb {
            input,
            out,
            field,
            severity,
            seed,
        }) => perturb_file(&input, &out, &field, &severity, seed),
        Some(Command::Dataset { action, data }) => {
            let data = dataset::location::data_dir(data.as_deref()).into_diagnostic()?;
            match action {
                DatasetAction::Regenerate => {
                    let report = dataset::regenerate(&data).into_diagnostic()?;
                    println!("{report:?}");
                    Ok(ExitCode::SUCCESS)
                }
                DatasetAction::Noise => {
                    let n = dataset::variants::write_noise(&data).into_diagnostic()?;
                    println!(
                        "wrote {n} noise variants to {}",
                        data.join(dataset::variants::NOISE_FILE).display()
                    );
                    Ok(ExitCode::SUCCESS)
                }
                DatasetAction::Verify => {
                    dataset::variants::verify_noise(&data).into_diagnostic()?;
                    dataset::verify(&data).into_diagnostic()?;
                    println!("dataset in {} reproduces byte for byte", data.display());
                    Ok(ExitCode::SUCCESS)
                }
            }
        }
    }
}
