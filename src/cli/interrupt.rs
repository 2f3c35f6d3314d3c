//! Signals: SIGINT, SIGTERM and SIGHUP end every command the same way. The cleanups the running
//! command registered run (`simulate` removes its partial outputs), one line goes to stderr,
//! and the exit status is 128 + the signal's number (130, 143, 129), as shells report it.

use std::io::Write;
use std::sync::Mutex;

type Cleanup = Box<dyn Fn() -> Option<String> + Send>;

static CLEANUPS: Mutex<Vec<Cleanup>> = Mutex::new(Vec::new());

/// Runs `cleanup` if a signal ends the command; the line it returns is added to the message.
pub(crate) fn on_interrupt(cleanup: impl Fn() -> Option<String> + Send + 'static) {
    if let Ok(mut list) = CLEANUPS.lock() {
        list.push(Box::new(cleanup));
    }
}

/// The cleanups, the one line, the exit.
fn finish(signal: &str, status: i32) -> ! {
    let said: Vec<String> = match CLEANUPS.lock() {
        Ok(list) => list.iter().filter_map(|c| c()).collect(),
        Err(_) => Vec::new(),
    };
    let line = if said.is_empty() { format!("interrupted by {signal}") } else { format!("interrupted by {signal}: {}", said.join("; ")) };
    let _ = writeln!(std::io::stderr(), "{line}");
    std::process::exit(status)
}

/// Takes SIGINT, SIGTERM and SIGHUP on one thread: they are blocked here, before any other
/// thread starts (threads inherit the mask), and `sigwait` returns them to that thread.
#[cfg(unix)]
pub(crate) fn install() {
    use nix::sys::signal::{SigSet, Signal};
    let mut set = SigSet::empty();
    for s in [Signal::SIGINT, Signal::SIGTERM, Signal::SIGHUP] {
        set.add(s);
    }
    if set.thread_block().is_err() {
        return;
    }
    std::thread::spawn(move || loop {
        if let Ok(signal) = set.wait() {
            finish(signal.as_str(), 128 + signal as i32);
        }
    });
}

/// Ctrl-C only, where there are no Unix signals.
#[cfg(not(unix))]
pub fn install() {
    let _ = ctrlc::set_handler(|| finish("Ctrl-C", 130));
}
