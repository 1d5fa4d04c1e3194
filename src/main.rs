//! Entry point: parse the command line; with no command, open the wizard.

fn main() {
    let cli = plumb::cli::parse();
    let code = match cli.command {
        Some(command) => plumb::cli::run(command),
        None => match plumb::ui::run() {
            Ok(()) => 0,
            Err(e) => {
                eprintln!(
                    "plumb: error: cannot open the window: {e}. Is a display available? The command line works without one: plumb --help"
                );
                1
            }
        },
    };
    std::process::exit(code);
}
