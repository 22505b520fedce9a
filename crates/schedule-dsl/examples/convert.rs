//! Converts a schedule between its two forms: text (`.dsl`) to JSON and
//! JSON to text, printing to stdout. Used to regenerate
//! `data/schedules/*.json` from the `.dsl` files.
use point_schedule_dsl::{Document, Format};
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: convert FILE.dsl|FILE.json");
        return ExitCode::from(2);
    };
    match Document::load(std::path::Path::new(&path)) {
        Ok(doc) => {
            match doc.format {
                Format::Text => print!(
                    "{}",
                    point_schedule_dsl::json::to_json_pretty(&doc.schedule)
                ),
                Format::Json => print!("{}", point_schedule_dsl::syntax::print(&doc.schedule)),
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprint!("{}", e.render());
            ExitCode::from(1)
        }
    }
}
