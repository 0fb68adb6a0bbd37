//! `knee_sim`: the command-line front of the library. Thin: parse, load parameters,
//! call the library, report errors with an exit status (0 ok, 1 run failed, 2 bad input).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match args.command.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let user = e.chain().any(|c| {
                c.downcast_ref::<knee_io::Error>()
                    .is_some_and(knee_io::Error::is_user_error)
                    || c.downcast_ref::<knee_core::Error>()
                        .is_some_and(knee_core::Error::is_user_error)
                    || c.downcast_ref::<cli::UsageError>().is_some()
            });
            eprintln!("error: {}", one_line(&e));
            if user {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

/// One line: the outermost context, then each cause that the text so far does not
/// already end with (errors that print their source, like "path: reason", would
/// otherwise repeat it).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for c in e.chain() {
        let s = c.to_string();
        if line.is_empty() {
            line = s;
        } else if !line.ends_with(&s) {
            line.push_str(": ");
            line.push_str(&s);
        }
    }
    line
}
