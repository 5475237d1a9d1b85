//! One file per subcommand: its clap arguments and its handler.

pub mod calibrate;
pub mod calibrate_input;
pub mod calibrate_reference;
pub mod demo;
pub mod fuse;
mod fuse_read;
pub mod fuse_summary;
pub mod info;
pub mod live;
pub mod regions;
pub mod reproduce;
pub mod simulate;

/// The arguments of `cdpm NAME INPUT --robot ROBOT --output OUTPUT` with every other flag at
/// its command-line default ([`args_with_defaults`]).
pub(crate) fn io_args_with_defaults<A: clap::Args + clap::FromArgMatches>(
    name: &'static str,
    input: std::path::PathBuf,
    robot: std::path::PathBuf,
    output: std::path::PathBuf,
) -> A {
    let argv: [std::ffi::OsString; 5] = [
        input.into_os_string(),
        "--robot".into(),
        robot.into_os_string(),
        "--output".into(),
        output.into_os_string(),
    ];
    args_with_defaults(name, &argv)
}

/// A command's arguments from `argv` (its required ones) with every other flag at its
/// command-line default, read from the clap definition itself: for `demo`, `reproduce` and
/// tests, which run commands on their own files and override what they need.
pub(crate) fn args_with_defaults<A: clap::Args + clap::FromArgMatches>(
    name: &'static str,
    argv: &[std::ffi::OsString],
) -> A {
    let matches = A::augment_args(clap::Command::new(name))
        .no_binary_name(true)
        .try_get_matches_from(argv)
        .unwrap_or_else(|e| panic!("`cdpm {name}` with its required arguments: {e}"));
    A::from_arg_matches(&matches).expect("clap's own defaults are valid")
}
