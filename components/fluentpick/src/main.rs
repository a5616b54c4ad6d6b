//! `fluentpick`: the command line. `main` only parses and wires; each subcommand lives in its
//! own module with a `run(args) -> anyhow::Result<()>`.

use clap::{Parser, Subcommand};

mod bench_bus;
mod bench_policy;
mod demo_cmd;
mod experiments_cmd;
mod foxglove_cmd;
mod gp_cmd;
mod log_cmd;
mod replay_cmd;
mod robot_cmd;
mod run_cmd;
mod signals;

#[global_allocator]
// mimalloc, also under the C++ planner (why: the workspace manifest).
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[derive(Debug, Parser)]
#[command(
    name = "fluentpick",
    version,
    about = "Teach a robot arm fluent pick-and-place at non-zero velocity"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The whole teaching flow in lockstep simulation: demonstration, corrections, executions.
    Demo(demo_cmd::DemoArgs),
    /// The paper's experiments in simulation, beside its figures (REPORT.md).
    Experiments(experiments_cmd::ExperimentsArgs),
    /// Run one node live (`fluentpick run attractor --lcm-url udpm://...`).
    Run(run_cmd::RunArgs),
    /// Run every node in one process (memq by default; a udpm URL lets lcm-spy watch).
    Up(run_cmd::UpArgs),
    /// Read, record and replay LCM log files.
    #[command(subcommand)]
    Log(log_cmd::LogCommand),
    /// Bridges from the bus to other tools.
    #[command(subcommand)]
    Bridge(foxglove_cmd::BridgeCommand),
    /// The robot through the shim: recover after a fault.
    #[command(subcommand)]
    Robot(robot_cmd::RobotCommand),
    /// Replay nodes against an LCM log and compare what they publish with what it recorded.
    Replay(replay_cmd::ReplayArgs),
    /// Gaussian-process tools (for inspecting data and checking against other GP libraries).
    #[command(subcommand)]
    Gp(gp_cmd::GpCommand),
    /// Benchmarks.
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Debug, Subcommand)]
enum BenchCommand {
    /// Bus throughput and latency on memq and udpm.
    Bus(bench_bus::BenchBusArgs),
    /// Policy control-step and fit cost.
    Policy(bench_policy::BenchPolicyArgs),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    init_tracing(match cli.command {
        Command::Demo(_) | Command::Replay(_) => "warn",
        // Many teachings at once: their progress lines say what happened.
        Command::Experiments(_) => "error",
        _ => "info",
    });
    let result = match cli.command {
        Command::Demo(args) => demo_cmd::run(args),
        Command::Experiments(args) => {
            let command: Vec<String> = std::env::args().skip(1).collect();
            experiments_cmd::run_experiments(args, &format!("fluentpick {}", command.join(" ")))
        }
        Command::Run(args) => run_cmd::run(args),
        Command::Up(args) => run_cmd::up(args),
        Command::Log(cmd) => log_cmd::run(cmd),
        Command::Replay(args) => replay_cmd::run(args),
        Command::Robot(cmd) => robot_cmd::run(cmd),
        Command::Bridge(cmd) => foxglove_cmd::run_bridge(cmd),
        Command::Gp(cmd) => gp_cmd::run(cmd),
        Command::Bench(BenchCommand::Bus(args)) => bench_bus::run(args),
        Command::Bench(BenchCommand::Policy(args)) => bench_policy::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("fluentpick: {err:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Logs go to stderr, filtered by `RUST_LOG` (default `info`), so stdout stays machine-readable.
/// The demo prints its own progress, so its default level is `warn`.
fn init_tracing(default_level: &str) {
    use tracing_subscriber::filter::Targets;
    use tracing_subscriber::prelude::*;
    let fallback = || default_level.parse::<Targets>().unwrap_or_default();
    let filter = match std::env::var("RUST_LOG") {
        Ok(spec) => spec.parse::<Targets>().unwrap_or_else(|e| {
            eprintln!("fluentpick: ignoring RUST_LOG={spec:?} ({e}); logging at {default_level}");
            fallback()
        }),
        Err(_) => fallback(),
    };
    tracing_subscriber::registry()
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                // Colours for a person at a terminal; plain text for files, pipes and containers.
                .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr())),
        )
        .with(filter)
        .init();
}
