#![forbid(unsafe_code)]
use clap::Parser;
use clap::error::ErrorKind;

fn main() {
    let cli = match pathlight::cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            e.exit()
        }
        Err(e) if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
        Err(e) => {
            // One line: clap's message up to its usage hint (a missing argument is named
            // on the line after the first), joined.
            let text = e.to_string();
            let msg: Vec<&str> = text
                .lines()
                .take_while(|l| !l.starts_with("Usage:"))
                .map(str::trim)
                .filter(|l| {
                    !l.is_empty()
                        && !l.starts_with("tip:")
                        && !l.starts_with("For more information")
                })
                .collect();
            if msg.is_empty() {
                eprintln!("error: invalid arguments");
            } else {
                eprintln!("{}", msg.join(" "));
            }
            std::process::exit(2);
        }
    };
    if let Err(e) = pathlight::cli::run(cli) {
        // One line: the error and its causes.
        let mut msg = e.to_string();
        for cause in e.chain().skip(1) {
            msg.push_str(": ");
            msg.push_str(&cause.to_string());
        }
        eprintln!("error: {}", msg.replace('\n', " "));
        std::process::exit(1);
    }
}
