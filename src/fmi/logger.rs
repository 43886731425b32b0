//! Log messages to the master's `fmi2CallbackLogger`, filtered by the
//! categories of `fmi2SetDebugLogging`.
//!
//! The logger is variadic and its message is a printf format string; the
//! standard also reserves `#` for value references (`#r12#` is "the Real
//! with value reference 12", §2.1.5: "If character # shall be included in
//! the message, it has to be prefixed with #"). So messages are formatted
//! in Rust and passed with every `%` written `%%` and every `#` written
//! `##`; no variable arguments are ever passed.
//!
//! Categories (declared in `<LogCategories>`):
//!
//! | category | what |
//! |---|---|
//! | `logEvents` | life cycle: instantiation, initialisation, reset, terminate, state save/restore |
//! | `logStep` | one line per communication step: time, internal steps, QP status, tracking error |
//! | `logStatusWarning` | messages with status fmi2Warning |
//! | `logStatusDiscard` | messages with status fmi2Discard (a step that could not be completed) |
//! | `logStatusError` | messages with status fmi2Error (why a call was refused or failed) |
//! | `logStatusFatal` | messages with status fmi2Fatal |
//! | `logAll` | all of the above |
//!
//! With `loggingOn = fmi2False` at instantiation only the four status
//! categories, `logStatusWarning`, `logStatusDiscard`, `logStatusError`
//! and `logStatusFatal`, are on: these explain a status the master gets
//! back (the standard expects every fmi2Error to come with an
//! explanation); they are not debug messages. (Until session 20 warnings
//! were off by default, so an fmi2Warning, such as a QP's best effort,
//! came with no word of why: FMI review.) With `loggingOn =
//! fmi2True` every category is on. `fmi2SetDebugLogging(on, 0, NULL)`
//! switches all categories on, or back to that default; with a list it
//! switches the named categories (`logAll`: every category) on or off and
//! leaves the others.

#![forbid(unsafe_code)]

use super::types::Status;

/// Where messages go (the master's logger, or a test's buffer).
pub trait LogSink: Send {
    /// `message` is the already escaped text.
    fn log(&self, status: Status, category: &str, message: &str);
}

/// A log category of this FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Category {
    Events,
    Step,
    StatusWarning,
    StatusDiscard,
    StatusError,
    StatusFatal,
}

impl Category {
    /// Every category in the order of `<LogCategories>` (`logAll` follows).
    pub const ALL: [Category; 6] = [
        Category::Events,
        Category::Step,
        Category::StatusWarning,
        Category::StatusDiscard,
        Category::StatusError,
        Category::StatusFatal,
    ];
    /// The name of the category that stands for all of them.
    pub const ALL_NAME: &'static str = "logAll";
    pub const ALL_DESCRIPTION: &'static str = "All of the categories above";

    pub fn name(self) -> &'static str {
        match self {
            Category::Events => "logEvents",
            Category::Step => "logStep",
            Category::StatusWarning => "logStatusWarning",
            Category::StatusDiscard => "logStatusDiscard",
            Category::StatusError => "logStatusError",
            Category::StatusFatal => "logStatusFatal",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Category::Events => "Life cycle: instantiation, initialisation, reset, termination, FMU state save and restore",
            Category::Step => "One line per communication step: time, internal steps, QP status, tracking error",
            Category::StatusWarning => "Messages with status fmi2Warning",
            Category::StatusDiscard => "Messages with status fmi2Discard (a step that could not be completed)",
            Category::StatusError => "Messages with status fmi2Error: why a call was refused or failed",
            Category::StatusFatal => "Messages with status fmi2Fatal",
        }
    }

    /// The category a message of this status belongs to, for statuses
    /// other than OK.
    pub fn for_status(status: Status) -> Option<Category> {
        match status {
            Status::Ok | Status::Pending => None,
            Status::Warning => Some(Category::StatusWarning),
            Status::Discard => Some(Category::StatusDiscard),
            Status::Error => Some(Category::StatusError),
            Status::Fatal => Some(Category::StatusFatal),
        }
    }

    /// Whether this is the category of a status (on by default).
    fn is_status(self) -> bool {
        !matches!(self, Category::Events | Category::Step)
    }

    fn index(self) -> usize {
        Category::ALL
            .iter()
            .position(|&c| c == self)
            .expect("listed")
    }
}

/// `%` → `%%` and `#` → `##`.
pub fn escape(message: &str) -> String {
    let mut out = String::with_capacity(message.len() + 8);
    for c in message.chars() {
        match c {
            '%' => out.push_str("%%"),
            '#' => out.push_str("##"),
            '\0' => out.push_str("\\0"),
            c => out.push(c),
        }
    }
    out
}

/// The instance's logger: the sink and the enabled categories.
pub struct Logger {
    sink: Option<Box<dyn LogSink>>,
    enabled: [bool; 6],
}

impl Logger {
    pub fn new(sink: Option<Box<dyn LogSink>>, logging_on: bool) -> Logger {
        let mut l = Logger {
            sink,
            enabled: [false; 6],
        };
        l.set_all(logging_on);
        l
    }

    /// All categories on, or the default (the status categories).
    fn set_all(&mut self, on: bool) {
        for c in Category::ALL {
            self.enabled[c.index()] = on || c.is_status();
        }
    }

    pub fn is_enabled(&self, c: Category) -> bool {
        self.enabled[c.index()]
    }

    /// `fmi2SetDebugLogging`. Returns the unknown category names, which are
    /// ignored.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Vec<String> {
        if categories.is_empty() {
            self.set_all(on);
            return Vec::new();
        }
        let mut unknown = Vec::new();
        for &name in categories {
            if name == Category::ALL_NAME {
                self.enabled = [on; 6];
            } else if let Some(c) = Category::ALL.iter().find(|c| c.name() == name) {
                self.enabled[c.index()] = on;
            } else {
                unknown.push(name.to_string());
            }
        }
        unknown
    }

    /// Logs `message` under `category` if it is enabled.
    pub fn log(&self, status: Status, category: Category, message: &str) {
        if let Some(sink) = &self.sink {
            if self.is_enabled(category) {
                sink.log(status, category.name(), &escape(message));
            }
        }
    }

    /// Logs a message whose category follows from its status (warning,
    /// discard, error, fatal).
    pub fn status(&self, status: Status, message: &str) {
        if let Some(c) = Category::for_status(status) {
            self.log(status, c, message);
        }
    }
}

#[cfg(test)]
pub(crate) mod testing {
    use super::*;
    use std::sync::{Arc, Mutex};

    /// A sink that keeps the messages.
    #[derive(Clone, Default)]
    pub struct Capture(pub Arc<Mutex<Vec<(Status, String, String)>>>);

    impl LogSink for Capture {
        fn log(&self, status: Status, category: &str, message: &str) {
            self.0
                .lock()
                .unwrap()
                .push((status, category.to_string(), message.to_string()));
        }
    }

    impl Capture {
        pub fn messages(&self) -> Vec<(Status, String, String)> {
            self.0.lock().unwrap().clone()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::testing::Capture;
    use super::*;

    #[test]
    fn escapes_percent_and_hash() {
        assert_eq!(escape("100% of #r12# a\0b"), "100%% of ##r12## a\\0b");
    }

    #[test]
    fn statuses_to_act_on_by_default_and_categories_switch() {
        let cap = Capture::default();
        let mut l = Logger::new(Some(Box::new(cap.clone())), false);
        l.log(Status::Ok, Category::Events, "hidden");
        l.log(Status::Ok, Category::Step, "hidden");
        l.status(Status::Warning, "shown");
        l.status(Status::Error, "shown");
        assert_eq!(cap.messages().len(), 2);
        l.status(Status::Discard, "shown");
        assert_eq!(cap.messages().len(), 3);
        cap.0.lock().unwrap().clear();
        l.status(Status::Error, "shown");
        assert!(l.set_debug_logging(true, &["logEvents", "nope"]) == vec!["nope".to_string()]);
        l.log(Status::Ok, Category::Events, "now shown");
        l.log(Status::Ok, Category::Step, "still hidden");
        assert_eq!(cap.messages().len(), 2);
        l.set_debug_logging(false, &["logAll"]);
        l.status(Status::Error, "hidden too");
        assert_eq!(cap.messages().len(), 2);
        l.set_debug_logging(false, &[]);
        l.status(Status::Error, "errors back");
        assert_eq!(cap.messages().len(), 3);
        assert_eq!(cap.messages()[2].1, "logStatusError");
    }

    #[test]
    fn each_status_is_logged_under_its_own_category() {
        // documented: logStatusWarning, …Discard, …Error, …Fatal carry the
        // messages of their status; fmi2OK and fmi2Pending have none
        let cap = Capture::default();
        let mut l = Logger::new(Some(Box::new(cap.clone())), false);
        for (status, name) in [
            (Status::Warning, "logStatusWarning"),
            (Status::Discard, "logStatusDiscard"),
            (Status::Error, "logStatusError"),
            (Status::Fatal, "logStatusFatal"),
        ] {
            cap.0.lock().unwrap().clear();
            l.status(status, "m");
            assert_eq!(
                cap.messages(),
                vec![(status, name.to_string(), "m".to_string())]
            );
        }
        cap.0.lock().unwrap().clear();
        l.status(Status::Ok, "none");
        l.status(Status::Pending, "none");
        assert!(cap.messages().is_empty());
        // switching one status category off leaves the others
        assert!(l.set_debug_logging(false, &["logStatusError"]).is_empty());
        l.status(Status::Error, "hidden");
        l.status(Status::Fatal, "shown");
        assert_eq!(cap.messages().len(), 1);
        assert_eq!(cap.messages()[0].1, "logStatusFatal");
    }
}
