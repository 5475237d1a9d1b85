//! Lines of a robot file's fields, for error messages. serde reports where the syntax or a
//! type is wrong; what `validate` and the robot's construction find wrong afterwards is
//! found again here by a scan of the text, which knows TOML's `[[cable]]` / `[table]`
//! headers and `key = value` lines (inline tables fall back to their header's line).

/// Where a field lives in a robot file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Section<'a> {
    /// Before the first header.
    Top,
    /// The `i`-th `[[cable]]` (0-based).
    Cable(usize),
    /// A `[name]` table, or a top-level `name = { … }` inline table.
    Table(&'a str),
}

/// The 1-based line of `key` in `section`; without a key (or when the key is not written
/// there) the section's header line. `None` when the text has no such section.
pub(crate) fn line_of(text: &str, section: Section<'_>, key: Option<&str>) -> Option<usize> {
    let mut current = Section::Top;
    let mut cables = 0;
    let mut header = None;
    for (n, raw) in text.lines().enumerate() {
        let line = raw.trim_start();
        if let Some(rest) = line.strip_prefix("[[") {
            current = if rest.trim_start().starts_with("cable") {
                cables += 1;
                Section::Cable(cables - 1)
            } else {
                Section::Table("")
            };
        } else if let Some(rest) = line.strip_prefix('[') {
            let name = rest.split(']').next().unwrap_or("").trim();
            current = match name {
                "attitude" => Section::Table("attitude"),
                "tilt" => Section::Table("tilt"),
                "log" => Section::Table("log"),
                "log.csv" => Section::Table("log.csv"),
                _ => Section::Table(""),
            };
        } else {
            // A top-level inline table (`attitude = { … }`) is that table's header.
            if current == Section::Top
                && let Section::Table(t) = section
                && is_key(line, t)
            {
                header = header.or(Some(n + 1));
                if key.is_none() {
                    return header;
                }
            }
            if current == section
                && let Some(k) = key
                && is_key(line, k)
            {
                return Some(n + 1);
            }
            continue;
        }
        if current == section {
            header = Some(n + 1);
            if key.is_none() {
                return header;
            }
        }
    }
    header
}

/// Whether a (left-trimmed) line assigns `key`.
fn is_key(line: &str, key: &str) -> bool {
    line.strip_prefix(key)
        .or_else(|| line.strip_prefix(&format!("\"{key}\"")))
        .is_some_and(|rest| rest.trim_start().starts_with('='))
}

/// The 1-based line and column of byte `offset` in `bytes`.
pub(crate) fn line_column(bytes: &[u8], offset: usize) -> (usize, usize) {
    let before = &bytes[..offset.min(bytes.len())];
    let line = 1 + before.iter().filter(|&&b| b == b'\n').count();
    let column = 1 + before.iter().rev().take_while(|&&b| b != b'\n').count();
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "model = \"spatial_rigid\"\nsigma_length = 1e300\n\
attitude = { sigma = 0.01 }\n\n[[cable]]\nanchor = [0, 0, 1]\n\n[[cable]]\n\
anchor = [1, 0, 1]\nframe = [[1,0,0],[0,1,0],[0,0,2]]\n\n[tilt]\nsigma = -1\n";

    #[test]
    fn finds_keys_headers_and_inline_tables() {
        assert_eq!(line_of(TEXT, Section::Top, Some("sigma_length")), Some(2));
        assert_eq!(line_of(TEXT, Section::Top, Some("alpha_angle")), None);
        assert_eq!(line_of(TEXT, Section::Cable(1), Some("frame")), Some(10));
        // A key not written in its cable: the cable's header.
        assert_eq!(line_of(TEXT, Section::Cable(0), Some("frame")), Some(5));
        assert_eq!(line_of(TEXT, Section::Cable(2), None), None);
        assert_eq!(
            line_of(TEXT, Section::Table("tilt"), Some("sigma")),
            Some(13)
        );
        assert_eq!(
            line_of(TEXT, Section::Table("attitude"), Some("sigma")),
            Some(3)
        );
        assert_eq!(line_of(TEXT, Section::Table("log"), None), None);
    }

    #[test]
    fn line_and_column_of_a_byte() {
        assert_eq!(line_column(b"ab\ncd\xff", 5), (2, 3));
        assert_eq!(line_column(b"\xff", 0), (1, 1));
    }
}
