//! Entry point: parse the command line; with no command, open the wizard.

use clap::Parser;

fn main() {
    let cli = plumb::cli::Cli::parse();
    let code = match cli.command {
        Some(command) => plumb::cli::run(command),
        None => {
            use clap::CommandFactory;
            let _ = plumb::cli::Cli::command().print_help();
            0
        }
    };
    std::process::exit(code);
}
