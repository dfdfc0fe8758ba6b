//! Runs isolated from panics. [`catch`] runs a closure and turns a panic into a
//! [`Panic`]: its message and where it happened, on one line. `trajred fuzz` counts a
//! scene that panicked as its own outcome instead of ending the program, and the binary
//! reports a panic that escapes a command as one line with exit status 70. Both need
//! the release profile's `panic = "unwind"`.
//!
//! A panic inside [`catch`] prints nothing: a panic hook, installed on the first call,
//! records its message for the catch to return. Panics elsewhere go on to the hook that
//! was there before (the default prints them with a backtrace note), unless [`quiet`]
//! was called: the binary calls it, as it reports every panic itself.

use std::cell::{Cell, RefCell};
use std::panic::{self, AssertUnwindSafe, PanicHookInfo};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once};

/// A panic caught by [`catch`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Panic {
    /// Where it happened and what it said, on one line:
    /// `src/plan/route.rs:380:28: slice index starts at 1 but ends at 0`.
    pub message: String,
}

impl std::fmt::Display for Panic {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

thread_local! {
    /// How many [`catch`]es this thread is inside.
    static DEPTH: Cell<usize> = const { Cell::new(0) };
    /// The last panic recorded on this thread.
    static LAST: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Set by [`quiet`]: the hook records every panic and prints none.
static QUIET: AtomicBool = AtomicBool::new(false);

/// The last panic recorded on any thread, for a panic that a thread pool resumed on
/// the catching thread (the hook ran on the worker, which records it only after
/// [`quiet`]): `(payload text, message)`.
static ANY: Mutex<Option<(String, String)>> = Mutex::new(None);

static HOOK: Once = Once::new();

/// Runs `f`; a panic in it becomes `Err`, its message recorded instead of printed.
///
/// ```
/// use trajred::report::panics::catch;
/// assert_eq!(catch(|| 2 + 2), Ok(4));
/// let p = catch(|| -> () { panic!("no such cell") }).unwrap_err();
/// assert!(p.message.ends_with(": no such cell"), "{p}");
/// ```
pub fn catch<T>(f: impl FnOnce() -> T) -> Result<T, Panic> {
    install();
    LAST.with(|l| l.borrow_mut().take());
    DEPTH.with(|d| d.set(d.get() + 1));
    let result = panic::catch_unwind(AssertUnwindSafe(f));
    DEPTH.with(|d| d.set(d.get() - 1));
    result.map_err(|payload| {
        let text = one_line(&payload_text(payload.as_ref()));
        let from_pool = || {
            let mut any = ANY.lock().ok()?;
            let (t, _) = any.as_ref()?;
            (*t == text).then(|| any.take().map(|(_, m)| m))?
        };
        let message = LAST
            .with(|l| l.borrow_mut().take())
            .or_else(from_pool)
            .unwrap_or(text);
        Panic { message }
    })
}

/// From now on no panic prints its message: each is recorded for [`catch`] (the
/// binary, which reports a panic as one line).
pub fn quiet() {
    install();
    QUIET.store(true, Ordering::Relaxed);
}

fn install() {
    HOOK.call_once(|| {
        let previous = panic::take_hook();
        panic::set_hook(Box::new(move |info| {
            let inside = DEPTH.try_with(Cell::get).unwrap_or(0) > 0;
            if !inside && !QUIET.load(Ordering::Relaxed) {
                return previous(info);
            }
            let text = one_line(&payload_text(info.payload()));
            let message = describe(info, &text);
            let _ = LAST.try_with(|l| *l.borrow_mut() = Some(message.clone()));
            if let Ok(mut any) = ANY.lock() {
                *any = Some((text, message));
            }
        }));
    });
}

/// `FILE:LINE:COLUMN: TEXT`, or the text alone without a location.
fn describe(info: &PanicHookInfo<'_>, text: &str) -> String {
    match info.location() {
        Some(l) => format!("{}:{}:{}: {text}", l.file(), l.line(), l.column()),
        None => text.to_string(),
    }
}

/// The text of a panic's payload (`panic!` gives a `&str` or a `String`).
fn payload_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// The non-empty lines of `s`, trimmed, joined by `; `.
fn one_line(s: &str) -> String {
    let lines: Vec<&str> = s.lines().map(str::trim).filter(|l| !l.is_empty()).collect();
    lines.join("; ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_is_caught_with_its_place_on_one_line() {
        let p = catch(|| assert_eq!(1 + 1, 3, "two\nlines")).unwrap_err();
        assert!(p.message.starts_with("src/report/panics.rs:"), "{p}");
        assert!(!p.message.contains('\n'), "{p}");
        assert!(
            p.message.ends_with("failed: two; lines; left: 2; right: 3"),
            "{p}"
        );
        // Nested, and the outer catch still works after it.
        let outer = catch(|| catch(|| panic!("inner")).unwrap_err().message);
        assert!(outer.unwrap().ends_with(": inner"));
        assert_eq!(catch(|| "fine"), Ok("fine"));
    }
}
