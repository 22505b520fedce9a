//! Long calls without the GIL, stoppable with Ctrl-C: the work runs on a
//! scoped thread while the calling thread, with the GIL released, waits in
//! slices of at most 100 ms and checks for signals in between. On
//! KeyboardInterrupt it sets the bench's cancellation token (the one the
//! CLI's SIGINT handler sets), waits for the work to wind down (runs under
//! way finish and are kept) and raises.

use point_bench::cancel::Cancel;
use pyo3::prelude::*;
use std::sync::mpsc;
use std::time::Duration;

/// How often the waiting thread looks for signals.
const POLL: Duration = Duration::from_millis(100);

/// Runs `work` with the GIL released, checking for signals every 100 ms.
pub fn run<T: Send>(
    py: Python<'_>,
    cancel: &Cancel,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel();
        // `detach` wants what it borrows to be shareable.
        let rx = std::sync::Mutex::new(rx);
        // A panic of the work is caught here, so that it becomes a Python
        // exception rather than a panic of the scope.
        scope.spawn(move || {
            let _ = tx.send(std::panic::catch_unwind(std::panic::AssertUnwindSafe(work)));
        });
        loop {
            match py.detach(|| rx.lock().expect("receiver lock").recv_timeout(POLL)) {
                Ok(Ok(v)) => return Ok(v),
                Ok(Err(_)) | Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(pyo3::exceptions::PyRuntimeError::new_err(
                        "point_bench: internal error (a panic; its message is on stderr)",
                    ));
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(interrupt) = py.check_signals() {
                        cancel.cancel();
                        // Let the work stop cleanly; its result is dropped.
                        let _ = py.detach(|| rx.lock().expect("receiver lock").recv());
                        return Err(interrupt);
                    }
                }
            }
        }
    })
}
