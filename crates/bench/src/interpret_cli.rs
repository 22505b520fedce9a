//! `point-bench interpret`: instructions in, predicted behaviours and
//! checked schedules out, with any backend.
//!
//! Input lines are `{"id","instruction","context":{"lane_count","ego_lane"}}`
//! (ego lane from the right, 0 = rightmost); output lines are
//! `{"id","behaviours","schedule","diagnostics","fallback"}`, in input order.
//! The whole input is validated before the first instruction is sent. The
//! `oracle` looks the instructions up in the dataset's labels
//! (`<data>/instructions.jsonl`); an instruction it has no label for falls
//! back with a diagnostic saying so.

use clap::Args;
use miette::{IntoDiagnostic, LabeledSpan, NamedSource, Result, miette};
use point_bench::backends::{BackendOptions, Backends, Explained};
use point_bench::dataset;
use point_bench::llm_spec::LlmSpec;
use point_llm_client::interpret_file::{
    InterpretFileError, InterpretOptions, InterpretSummary, interpret_file_with,
};
use point_llm_client::interpreter::{Interpreter, OracleInterpreter, RulesInterpreter};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `point-bench interpret`.
#[derive(Args, Debug, Clone)]
pub struct InterpretArgs {
    /// The backend: oracle, rules, local, an http(s):// base URL, record:FILE@TARGET, replay:FILE[@TARGET] or reply:FILE.
    #[arg(long)]
    llm: String,
    /// Input JSONL: {"id","instruction","context":{"lane_count","ego_lane"}} per line.
    #[arg(long)]
    input: PathBuf,
    /// Output JSONL: {"id","behaviours","schedule","diagnostics","fallback"} per line.
    #[arg(long)]
    out: PathBuf,
    /// Model name for URL backends (the API key comes from POINT_LLM_API_KEY, if set).
    #[arg(long)]
    model: Option<String>,
    /// Limit on one HTTP request to an LLM server, from connecting to the last body byte, in
    /// seconds (default 120 for URLs, 600 for local). Each of the up to 4 tries of a call gets
    /// its own.
    #[arg(long, value_name = "SECONDS", value_parser = point_bench::backends::parse_request_timeout)]
    request_timeout: Option<std::time::Duration>,
    /// Leave the scene description out of the prompt (the "w.o. Context" ablation).
    #[arg(long)]
    no_context: bool,
    /// Also write every full interpretation record (raw replies, stage failures, usage) here.
    #[arg(long)]
    records: Option<PathBuf>,
    /// Token limit of each LLM reply (default 2048; a reply cut off there is a failure that
    /// gets the repair round).
    #[arg(long)]
    max_tokens: Option<u32>,
    /// Instructions interpreted at once (default: the number of cores).
    #[arg(short = 'j', long)]
    jobs: Option<usize>,
    /// Dataset directory (the oracle's labels are its instructions.jsonl; default: $POINT_DATA, else the installed or repository copy).
    #[arg(long)]
    data: Option<PathBuf>,
}

/// The diagnostic of a malformed input line, pointing at the line.
fn bad_line(path: &Path, line: usize, why: &str) -> miette::Report {
    let Ok(text) = std::fs::read_to_string(path) else {
        return miette!("{}:{line}: {why}", path.display());
    };
    let start: usize = text
        .split_inclusive('\n')
        .take(line - 1)
        .map(str::len)
        .sum();
    let len = text[start..].lines().next().map_or(0, str::len);
    miette!(
        labels = vec![LabeledSpan::at(start..start + len, why.to_string())],
        "{}:{line}: malformed input line: {why}",
        path.display()
    )
    .with_source_code(NamedSource::new(path.display().to_string(), text))
}

/// Runs `point-bench interpret`.
pub fn interpret(args: InterpretArgs) -> Result<ExitCode> {
    let spec = LlmSpec::parse(&args.llm).map_err(|e| miette!("--llm: {e}"))?;
    let options = BackendOptions {
        request_timeout: args.request_timeout,
    };
    let backends =
        Backends::with_options(std::slice::from_ref(&spec), args.model.as_deref(), options)
            .map_err(|e| miette!("{e}"))?
            .with_max_tokens(args.max_tokens);
    let interpreter: Box<dyn Interpreter> = match &spec {
        LlmSpec::Oracle => {
            let data =
                dataset::location::data_dir(args.data.as_deref()).map_err(|e| miette!("{e}"))?;
            let labels = data.join("instructions.jsonl");
            Box::new(Explained(
                OracleInterpreter::load(&labels).map_err(|e| miette!("oracle labels: {e}"))?,
            ))
        }
        LlmSpec::Rules => Box::new(Explained(RulesInterpreter)),
        llm => backends.llm_interpreter(llm),
    };
    let options = InterpretOptions {
        concurrency: args
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            .max(1),
        with_context: !args.no_context,
        records: args.records.clone(),
    };
    let summary: InterpretSummary = backends
        .block_on(interpret_file_with(
            interpreter.as_ref(),
            &args.input,
            &args.out,
            &options,
        ))
        .map_err(|e| match e {
            InterpretFileError::BadLine { path, line, why } => bad_line(&path, line, &why),
            e => miette!("{e}"),
        })?;
    let model = backends.model(&spec);
    println!(
        "{} instructions with {spec}{}: {} accepted, {} repaired, {} fallback; {} calls, {} prompt + {} completion tokens, {} ms LLM time -> {}",
        summary.total,
        if model == "-" {
            String::new()
        } else {
            format!(" ({model})")
        },
        summary.accepted_first,
        summary.repaired,
        summary.fallback,
        summary.calls,
        summary.usage.prompt_tokens,
        summary.usage.completion_tokens,
        summary.latency_ms,
        args.out.display()
    );
    std::io::Write::flush(&mut std::io::stdout()).into_diagnostic()?;
    Ok(ExitCode::SUCCESS)
}
