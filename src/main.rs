#![forbid(unsafe_code)]
use clap::Parser;

fn main() {
    let cli = pathlight::cli::Cli::parse();
    if let Err(e) = pathlight::cli::run(cli) {
        // One line: the error and its causes.
        let mut msg = e.to_string();
        for cause in e.chain().skip(1) {
            msg.push_str(": ");
            msg.push_str(&cause.to_string());
        }
        eprintln!("error: {msg}");
        std::process::exit(1);
    }
}
