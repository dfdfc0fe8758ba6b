//! The `trajred` command line. See `trajred --help`; the commands are in [`cli`].
//!
//! Bad input ends with one line on standard error and exit status 2; nothing is written
//! for a run that fails, and every file is written under a temporary name and renamed
//! when complete. A panic (an internal error) is caught here and ends with one line,
//! `trajred: internal error: PLACE: MESSAGE (scenario NAME)`, and exit status 70: no
//! panic prints its own message or a backtrace ([`trajred::report::panics::quiet`]).
//! A standard output closed early (`trajred … | head`) ends quietly with 141, as a tool
//! stopped by SIGPIPE.

mod cli;

use clap::error::{ContextKind, ContextValue, ErrorKind};
use clap::Parser;
use cli::args::{Cli, Command};
use cli::{internal_error, usage, Failure, INTERNAL_ERROR};
use std::process::ExitCode;
use trajred::report::panics;

fn main() -> ExitCode {
    panics::quiet();
    let result = panics::catch(parse_and_dispatch).unwrap_or_else(|p| {
        if closed_output(&p) {
            // Standard output went away (`trajred … | head`): stop as a tool stopped by
            // SIGPIPE does, quietly, with 128 + 13.
            return Err(Failure(String::new(), CLOSED_OUTPUT));
        }
        Err(internal_error(&p))
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure(_, CLOSED_OUTPUT)) => ExitCode::from(CLOSED_OUTPUT),
        Err(Failure(msg, code)) => {
            let kind = if code == INTERNAL_ERROR {
                "internal error"
            } else {
                "error"
            };
            eprintln!("trajred: {kind}: {msg}");
            ExitCode::from(code)
        }
    }
}

/// The exit status when standard output was closed before trajred finished writing to
/// it: 128 + SIGPIPE, what a shell reports for a tool that signal stopped.
const CLOSED_OUTPUT: u8 = 141;

/// True when the panic `p` is the standard library's on a write to a closed standard
/// output (`failed printing to stdout: Broken pipe`).
fn closed_output(p: &panics::Panic) -> bool {
    p.message.contains("failed printing to stdout") && p.message.contains("Broken pipe")
}

fn parse_and_dispatch() -> Result<(), Failure> {
    match Cli::try_parse() {
        Ok(cli) => dispatch(cli),
        Err(e) => match e.kind() {
            ErrorKind::DisplayHelp | ErrorKind::DisplayVersion => {
                print!("{}", e.render());
                Ok(())
            }
            _ => Err(usage(one_line(&e))),
        },
    }
}

fn dispatch(cli: Cli) -> Result<(), Failure> {
    match cli.command {
        None => cli::run::built_in(&cli.run),
        Some(Command::Run(args)) => cli::run::files(&args),
        Some(Command::List) => cli::list(),
        Some(Command::Show { name, full }) => cli::show(&name, full),
        Some(Command::Schema) => {
            print!("{}", trajred::scenario::schema::schema_text());
            Ok(())
        }
        Some(Command::Dynamics(args)) => cli::dynamics::run(&args),
        Some(Command::Bench(args)) => cli::bench::run(&args),
        Some(Command::Sweep(args)) => cli::sweep::run(&args),
        Some(Command::Fuzz(args)) => cli::fuzz::run(&args),
        Some(Command::Compare(args)) => cli::compare::run(&args),
    }
}

/// A clap error as one line, in trajred's words where it has them: `--grid: `9y5` is
/// not of the form AxB; …` for a value a flag's parser refused, `unknown option
/// `--bogus``, `unknown command `frob``; clap's own first paragraph otherwise.
fn one_line(e: &clap::Error) -> String {
    let context = |kind| match e.get(kind) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        _ => None,
    };
    // "--grid <CxR>" names the flag `--grid`.
    let arg = context(ContextKind::InvalidArg)
        .map(|a| a.split(' ').next().unwrap_or_default().to_string());
    match (e.kind(), arg) {
        (ErrorKind::ValueValidation, Some(flag)) => {
            if let Some(why) = std::error::Error::source(e) {
                return format!("{flag}: {why}");
            }
        }
        (ErrorKind::UnknownArgument, Some(arg)) if arg.starts_with('-') => {
            return format!("unknown option `{arg}`");
        }
        (ErrorKind::UnknownArgument, Some(arg)) => {
            return format!("unexpected argument `{arg}`");
        }
        (ErrorKind::InvalidSubcommand, _) => {
            if let Some(name) = context(ContextKind::InvalidSubcommand) {
                return format!("unknown command `{name}`");
            }
        }
        _ => {}
    }
    let text = e.render().to_string();
    let first = text.split("\n\n").next().unwrap_or_default();
    let words: Vec<&str> = first.split_whitespace().collect();
    words.join(" ").trim_start_matches("error: ").to_string()
}
