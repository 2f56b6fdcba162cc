//! The errors of loading the model and of [`crate::Node::start`].

use super::args::ParamsFilesError;
use super::frames::FramesError;
use super::log::LogLevelError;
use super::names::NamesError;
use super::params::SettingsError;
use super::publish::DdsError;
use axode_core::analyzer::SetupError;
use axode_core::urdf::UrdfError;

/// Errors loading the model (a URDF, then the analyzer on it).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LoadError {
    /// URDF text that does not load (`robot_description`, a message, the built-in model).
    #[error(transparent)]
    Urdf(#[from] UrdfError),
    /// The file `urdf_path` cannot be read (a file that reads but does not load is
    /// [`LoadError::Urdf`], which names the file).
    #[error("cannot read urdf_path {path}: {message}")]
    UrdfPath {
        /// The file.
        path: String,
        /// The cause.
        message: String,
    },
    /// The loader thread ended without a result (it panicked).
    #[error("the loader thread ended without a result")]
    Worker,
    /// `base_frame` or `pairs` do not fit the model.
    #[error("{origin}: {source}")]
    Setup {
        /// Where the model comes from (`robot_description`, a file, a topic).
        origin: String,
        /// The cause.
        source: SetupError,
    },
}

/// Errors of [`crate::Node::start`].
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The node name or namespace.
    #[error(transparent)]
    Names(#[from] NamesError),
    /// A `--log-level`.
    #[error(transparent)]
    LogLevel(#[from] LogLevelError),
    /// A `--params-file`.
    #[error(transparent)]
    ParamsFiles(#[from] ParamsFilesError),
    /// The parameters' values.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The SIGINT/SIGTERM handlers could not be installed.
    #[error("{source}")]
    SignalHandler {
        /// The cause.
        source: std::io::Error,
    },
    /// The stop signals could not be blocked.
    #[error("cannot block signals: {source}")]
    BlockSignals {
        /// The cause.
        source: std::io::Error,
    },
    /// The model.
    #[error(transparent)]
    Load(#[from] LoadError),
    /// `--demo` without a model.
    #[error("--demo needs a model")]
    DemoWithoutModel,
    /// The DDS entities or the parameter services.
    #[error(transparent)]
    Dds(#[from] DdsError),
    /// The frame output's settings.
    #[error(transparent)]
    Frames(#[from] FramesError),
}
