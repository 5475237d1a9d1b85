//! What the integration tests share: running the binary, simulated logs, and the files left
//! in a folder.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn cdpm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cdpm"))
        .args(args)
        .output()
        .expect("cdpm runs")
}

pub fn cdpm_command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_cdpm"))
}

pub fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts the exit code.
pub fn code(o: &Output, expected: i32) {
    assert_eq!(o.status.code(), Some(expected), "{}", text(o));
}

/// `cdpm simulate --robot ROBOT -o DIR/NAME EXTRA…`, which must succeed; the log's path.
pub fn simulate(dir: &Path, name: &str, robot: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let o = cdpm(&[&["simulate", "--robot", robot, "-o", s(&out)], extra].concat());
    code(&o, 0);
    out
}

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The names in a folder, sorted.
pub fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The `.partial` temporaries in a folder.
pub fn partials(dir: &Path) -> Vec<String> {
    listing(dir)
        .into_iter()
        .filter(|n| n.ends_with(".partial"))
        .collect()
}

/// A small filesystem mounted at `dir` (a tmpfs of `size`, e.g. `"2m"`, with extra mount
/// options), or why one cannot be had here. Unmounted when dropped.
pub struct Mount {
    pub dir: PathBuf,
}

impl Mount {
    pub fn tmpfs(dir: &Path, size: &str, extra: &str) -> Result<Mount, String> {
        std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        let opts = format!("size={size}{extra}");
        let o = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &opts, "tmpfs", s(dir)])
            .output()
            .map_err(|e| format!("cannot run mount: {e}"))?;
        if !o.status.success() {
            return Err(format!(
                "mount -t tmpfs failed (needs root): {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ));
        }
        Ok(Mount {
            dir: dir.to_path_buf(),
        })
    }
}

impl Drop for Mount {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).output();
    }
}

/// Copies the log `input` to `output` with `jump` added to the length of cable `cable`
/// (from 0) in every JointState message from the `from`-th on: an encoder that jumped.
pub fn jump_cable(input: &Path, output: &Path, cable: usize, jump: f64, from: usize) {
    use cdpm_cli::channels::WriteMessages as _;
    use cdpm_cli::mcap_io::{AtomicMcapWriter, McapEvent, McapFile};
    use cdpm_cli::ros2::{self, JointState};
    let file = McapFile::open(input).unwrap();
    let mut w = AtomicMcapWriter::create(output).unwrap();
    let name = format!("cable{}_length", cable + 1);
    let mut k = 0;
    for ev in file.walk() {
        let McapEvent::Message(m) = ev.unwrap() else {
            continue;
        };
        let is_js = m
            .channel
            .schema
            .as_ref()
            .is_some_and(|s| ros2::is_type::<JointState>(&s.name));
        if !is_js {
            w.copy_message(&m).unwrap();
            continue;
        }
        let mut js: JointState = ros2::decode(&m.data).unwrap();
        if k >= from {
            for (n, p) in js.name.iter().zip(js.position.iter_mut()) {
                if *n == name {
                    *p += jump;
                }
            }
        }
        k += 1;
        let id = w.copy_channel(&m.channel).unwrap();
        w.write_ros2(id, m.log_time, &js).unwrap();
    }
    w.finish().unwrap();
}
