//! The node's log lines through `tracing`, printed on stderr in rcutils' default console
//! format `[SEVERITY] [SECONDS.NANOSECONDS] [LOGGER]: MESSAGE`, the logger being the node's
//! fully qualified name without the leading slash and with `.` for `/` (`/robot1/isa`
//! logs as `robot1.isa`), as rclcpp names a node's logger. The level comes from
//! `--ros-args --log-level LEVEL` (or `--log-level NAME:=LEVEL` for this node), else from
//! `RUST_LOG` when it is a bare level, else `info`.

use std::fmt;
use std::time::{SystemTime, UNIX_EPOCH};
use tracing::{Event, Level, Subscriber};
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::registry::LookupSpan;

/// rcutils' logger name of a node: `/robot1/isa` -> `robot1.isa`.
pub fn logger_name(fully_qualified: &str) -> String {
    fully_qualified.trim_start_matches('/').replace('/', ".")
}

/// A ROS 2 severity (`debug`, `info`, `warn`, `error`, `fatal`, any case); `fatal` is
/// `error` here. `None` if it is none of them.
pub fn parse_level(text: &str) -> Option<Level> {
    match text.to_ascii_lowercase().as_str() {
        "debug" => Some(Level::DEBUG),
        "info" => Some(Level::INFO),
        "warn" | "warning" => Some(Level::WARN),
        "error" | "fatal" => Some(Level::ERROR),
        "trace" => Some(Level::TRACE),
        _ => None,
    }
}

/// A `--log-level` value whose level is none of ROS 2's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--log-level `{rule}`: the level must be debug, info, warn, error or fatal")]
pub struct LogLevelError {
    /// The `--log-level` value (`LEVEL` or `NAME:=LEVEL`).
    pub rule: String,
}

/// The level for this node from the `--log-level` values (in order; `NAME:=LEVEL` applies
/// when NAME is this node's logger name or its last part), else `RUST_LOG` if it is a bare
/// level, else info. An unknown level is an error naming it.
pub fn level_for(logger: &str, log_levels: &[String]) -> Result<Level, LogLevelError> {
    let mut level = std::env::var("RUST_LOG")
        .ok()
        .and_then(|v| parse_level(v.trim()))
        .unwrap_or(Level::INFO);
    let short = logger.rsplit('.').next().unwrap_or(logger);
    for rule in log_levels {
        let (name, value) = match rule.split_once(":=") {
            Some((n, v)) => (Some(n), v),
            None => (None, rule.as_str()),
        };
        let l = parse_level(value).ok_or_else(|| LogLevelError { rule: rule.clone() })?;
        if name.map_or(true, |n| n == logger || n == short) {
            level = l;
        }
    }
    Ok(level)
}

/// rcutils' console format.
struct RosFormat {
    logger: String,
}

impl<S, N> FormatEvent<S, N> for RosFormat
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        let severity = match *event.metadata().level() {
            Level::ERROR => "ERROR",
            Level::WARN => "WARN",
            Level::INFO => "INFO",
            Level::DEBUG => "DEBUG",
            Level::TRACE => "DEBUG",
        };
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        write!(
            writer,
            "[{severity}] [{}.{:09}] [{}]: ",
            now.as_secs(),
            now.subsec_nanos(),
            self.logger
        )?;
        ctx.field_format().format_fields(writer.by_ref(), event)?;
        writeln!(writer)
    }
}

/// Installs the subscriber for this process (once; later calls change nothing).
pub fn init(logger: &str, level: Level) {
    let _ = tracing_subscriber::fmt()
        .with_max_level(level)
        .with_writer(std::io::stderr)
        .event_format(RosFormat {
            logger: logger.to_string(),
        })
        .try_init();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn logger_names_follow_rcl() {
        assert_eq!(logger_name("/axode"), "axode");
        assert_eq!(logger_name("/robot1/isa"), "robot1.isa");
    }

    #[test]
    fn log_levels_apply_to_this_node_only() {
        let l = |rules: &[&str]| {
            level_for(
                "robot1.isa",
                &rules.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            )
        };
        assert_eq!(l(&["debug"]).unwrap(), Level::DEBUG);
        assert_eq!(l(&["WARN"]).unwrap(), Level::WARN);
        assert_eq!(l(&["isa:=error"]).unwrap(), Level::ERROR);
        assert_eq!(l(&["robot1.isa:=debug"]).unwrap(), Level::DEBUG);
        assert_eq!(l(&["rviz2:=debug", "fatal"]).unwrap(), Level::ERROR);
        let err = l(&["loud"]).unwrap_err();
        assert!(err.to_string().contains("`loud`"), "{err}");
    }
}
