//! The command line: `serve` (the default) plus offline subcommands for scripted work.

mod mesh;
mod presets;
mod render;
mod serve;
mod simulate;
mod token;
mod tradeoff;
mod tradeoff_plot;
mod validate;
mod validate_plot;
mod worker;

use clap::{Parser, Subcommand};

/// toonwater: SPH water, marching-cubes surfaces and cartoon frames.
#[derive(Debug, Parser)]
#[command(version, about, long_about = None, args_conflicts_with_subcommands = true)]
pub struct Cli {
    /// With no subcommand: `serve` with these flags.
    #[command(flatten)]
    serve: serve::Args,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run the HTTP/WebSocket service (the default when no subcommand is given).
    // Boxed: the service's flags outweigh every other command's several times over.
    Serve(Box<serve::Args>),
    /// Simulate a scene offline and print per-frame health and a timing table.
    Simulate(simulate::Args),
    /// Simulate to a frame and write its marching-cubes surface as binary glTF (.glb).
    Mesh(mesh::Args),
    /// Simulate and write numbered cartoon PNG frames.
    Render(render::Args),
    /// List the built-in scenes, or print one as JSON to copy and edit.
    Presets(presets::Args),
    /// Measure the speed/accuracy trade: dam break × solvers × quality presets.
    Tradeoff(tradeoff::Args),
    /// Run distributed jobs' tasks from the database (`--database-url`, `--store-url`).
    Worker(worker::Args),
    /// Run a validation experiment (`spheric2`: SPHERIC benchmark test 2) and write its
    /// CSV, plot and table.
    Validate(validate::Args),
    /// Make a bearer token: its token-file line to stdout, the token to stderr.
    Token(token::Args),
}

/// Runs the CLI; returns the process exit code: 0, or 1 after printing the error with
/// its causes.
pub fn run() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command.unwrap_or(Command::Serve(Box::new(cli.serve))) {
        Command::Serve(args) => serve::run(*args),
        Command::Simulate(args) => simulate::run(args),
        Command::Mesh(args) => mesh::run(args),
        Command::Render(args) => render::run(args),
        Command::Presets(args) => presets::run(args),
        Command::Tradeoff(args) => tradeoff::run(args),
        Command::Validate(args) => validate::run(args),
        Command::Token(args) => token::run(args),
        Command::Worker(args) => worker::run(args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", chain(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, outermost first, as anyhow's `{:#}` writes them,
/// except that a cause already written at the end of the message before it is not written
/// again: some errors (a file that cannot be read) put their source in their own message.
fn chain(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let cause = cause.to_string();
        if text.ends_with(&cause) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&cause);
    }
    text
}

/// The scene `arg` names (a preset, `scaled_dam_break:N` or a JSON file), loaded; errors
/// say which scene it was.
fn load_scene(arg: &str) -> anyhow::Result<toonwater_engine::scene::Scene> {
    use anyhow::Context as _;
    toonwater_engine::scene::Scene::load(arg).with_context(|| format!("scene {arg}"))
}

#[cfg(test)]
mod tests {
    use super::chain;
    use anyhow::Context as _;

    #[test]
    fn the_error_chain_is_written_once_each() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        let e = Err::<(), _>(io).context("--out x.png").unwrap_err();
        assert_eq!(chain(&e), "--out x.png: no such file");
        let load = toonwater_engine::scene::Scene::load("missing/scene.json").unwrap_err();
        let e = Err::<(), _>(load)
            .context("scene missing/scene.json")
            .unwrap_err();
        let text = chain(&e);
        assert_eq!(text.matches("No such file").count(), 1, "{text}");
        assert!(text.starts_with("scene missing/scene.json: "), "{text}");
    }
}
