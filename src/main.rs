//! Entry point: parse the command line; with no command, open the wizard.

fn main() {
    let cli = plumb::cli::parse();
    // The data-parallel loops' pool (the k sweep, the gyroscope's turns, the noise axes):
    // named threads, as every thread of Plumb's is. Without it rayon starts an unnamed one.
    let _ = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("plumb-pool-{i}")).build_global();
    let code = match cli.command {
        Some(command) => plumb::cli::run(command),
        None => match cli.source.as_deref().map(str::parse::<plumb::source::spec::SourceSpec>).transpose() {
            Err(e) => {
                eprintln!("plumb: error: {e}");
                plumb::cli::EXIT_BAD_INPUT
            }
            Ok(source) => open_window(source, cli.capture.map(Into::into)),
        },
    };
    std::process::exit(code);
}

fn open_window(
    source: Option<plumb::source::spec::SourceSpec>,
    capture: Option<plumb::calib::capture::CaptureMode>,
) -> i32 {
    match plumb::ui::run(source, capture) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!(
                "plumb: error: cannot open the window: {e}. Is a display available? The command line works without one: plumb --help"
            );
            1
        }
    }
}
