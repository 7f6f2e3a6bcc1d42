use clap::{Parser, Subcommand};
use ridgeline::api::{self, Application};
use ridgeline::cli::{execute, Cli, Command};
use ridgeline::config::Config;
use std::process::ExitCode;

/// Ridgeline: safe, short, smooth 3-D UAV paths over real terrain.
/// With no command, runs the HTTP service (`serve`).
#[derive(Debug, Parser)]
#[command(name = "ridgeline", version, about)]
struct Args {
    /// Threads of the rayon pool for `plan` and `study`, and of the solver
    /// pool for `serve` unless `--solver-threads` is given.
    #[arg(long, global = true, env = "RIDGELINE_THREADS")]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Option<Top>,
}

#[derive(Debug, Subcommand)]
enum Top {
    /// Run the HTTP service (the default command).
    Serve(Config),
    /// Print the OpenAPI document (JSON).
    Openapi,
    /// Exit 0 when the local server's /livez answers 200 (container HEALTHCHECK).
    Healthcheck(api::HealthcheckArgs),
    #[command(flatten)]
    Cli(Command),
}

fn main() -> ExitCode {
    let args = Args::parse();
    // `--threads` / RIDGELINE_THREADS also sizes the solver pool unless
    // `--solver-threads` / RIDGELINE_SOLVER_THREADS says otherwise.
    let with_threads = |mut config: Config| {
        config.server.solver_threads = config.server.solver_threads.or(args.threads);
        config
    };
    let result = match args.command {
        None => serve(with_threads(Config::from_env())),
        Some(Top::Serve(config)) => serve(with_threads(config)),
        Some(Top::Openapi) => {
            use std::io::Write;
            // Ignore a closed pipe (`ridgeline openapi | head`).
            let _ = writeln!(std::io::stdout(), "{}", api::openapi_json());
            Ok(())
        }
        Some(Top::Healthcheck(check)) => api::run_healthcheck(&check).map_err(Into::into),
        Some(Top::Cli(command)) => execute(Cli {
            threads: args.threads,
            command,
        }),
    };
    // What the memory estimates are checked against (docs/operations.md, "Memory, quotas and crash loops").
    if std::env::var_os("RIDGELINE_REPORT_PEAK_RSS").is_some() {
        if let Some(bytes) = ridgeline::optim::peak_rss_bytes() {
            eprintln!("peak RSS: {bytes} bytes");
        }
    }
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `ridgeline serve`: the application (see [`Application`]) until SIGINT
/// or SIGTERM.
fn serve(config: Config) -> Result<(), Box<dyn std::error::Error>> {
    api::init_tracing(config.server.log_format);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .thread_name("ridgeline-http")
        .build()?;
    runtime
        .block_on(async {
            let app = Application::build(config).await?;
            app.run_until_stopped(api::shutdown_signal()).await
        })
        .map_err(|e| -> Box<dyn std::error::Error> { e })
}
