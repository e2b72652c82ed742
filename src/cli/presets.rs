//! `toonwater presets [NAME]`: list the built-in scenes or print one.

use toonwater_engine::scene::PRESETS;

/// Arguments of `presets`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print this preset's JSON instead of the list.
    name: Option<String>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match args.name {
        None => {
            for p in PRESETS {
                println!("{:<10} {}", p.name, p.summary);
            }
            Ok(())
        }
        Some(name) => match PRESETS.iter().find(|p| p.name == name) {
            Some(p) => {
                print!("{}", p.json);
                Ok(())
            }
            None => anyhow::bail!(
                "unknown preset `{name}`; known presets: {}",
                toonwater_engine::scene::preset_names().join(", ")
            ),
        },
    }
}
