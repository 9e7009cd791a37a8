//! The `dancegraph` command line: one module per subcommand, each with its own
//! `Args` and a fallible `run`.

use clap::{Parser, Subcommand};

pub mod analyze_motion;
pub mod analyze_music;
pub mod bench;
pub mod common;
pub mod evaluate;
pub mod generate;
pub mod ingest;
pub mod learn_correlations;
pub mod serve;

#[derive(Debug, Parser)]
#[command(
    name = "dancegraph",
    version,
    about = "Turn music into dance over a motion graph"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Add BVH clips (files or folders) to a motion library and rebuild its graph.
    Ingest(ingest::Args),
    /// Analyse one BVH clip: motion beats, tempo, 16-beat segments and their 37 features.
    AnalyzeMotion(analyze_motion::Args),
    /// Analyse one music file: beats, tempo, 16-beat segments and their 30 features.
    AnalyzeMusic(analyze_music::Args),
    /// Generate a dance for a music file.
    Generate(generate::Args),
    /// Score a dance against its music with objective measures.
    Evaluate(evaluate::Args),
    /// Learn music-to-motion feature correlations from example music/dance pairs.
    LearnCorrelations(learn_correlations::Args),
    /// Run the HTTP service.
    Serve(serve::Args),
    /// Time the pipeline stages in this build.
    Bench(bench::Args),
}

/// A command whose output goes to a pipe that closes early (`dancegraph evaluate … | head
/// -1`) ends quietly, as other command-line tools do, instead of `println!` panicking on
/// the broken pipe: Rust ignores SIGPIPE, this restores its default. Not for `serve`,
/// whose closed connections are errors to handle, not a reason to stop.
fn stop_quietly_on_a_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: `signal` only sets the process' disposition for SIGPIPE, and SIG_DFL is a
    // valid one; no handler of ours runs.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

pub fn run() -> anyhow::Result<()> {
    let cli = Cli::parse();
    // `serve` sets up logging itself, in the format its configuration asks for.
    if !matches!(cli.command, Command::Serve(_)) {
        let text = crate::telemetry::LogFormat::Text;
        crate::telemetry::init(crate::telemetry::DEFAULT_FILTER, text);
        stop_quietly_on_a_closed_pipe();
    }
    match cli.command {
        Command::Ingest(args) => ingest::run(args),
        Command::AnalyzeMotion(args) => analyze_motion::run(args),
        Command::AnalyzeMusic(args) => analyze_music::run(args),
        Command::Generate(args) => generate::run(args),
        Command::Evaluate(args) => evaluate::run(args),
        Command::LearnCorrelations(args) => learn_correlations::run(args),
        Command::Serve(args) => serve::run(args),
        Command::Bench(args) => bench::run(args),
    }
}
