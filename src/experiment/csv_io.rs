//! Dataset CSV files: read and write `t,u,y[,channels…]`.
//!
//! # Format
//!
//! ```text
//! # softpid dataset
//! # ts = 0.01
//! # warmup_rows = 250
//! # source = experiment
//! t,u,y,q1,q2
//! 0,27.5,0,0,0
//! 0.01,27.5,0.5288396191,-0.168,-0.063
//! ```
//!
//! * One header line naming the columns, then one row per sample, comma-separated. Columns
//!   `t` (s), `u` (input) and `y` (ΔR, cm) are found by name (case-insensitive, surrounding
//!   spaces and quotes ignored), in any order; every other column becomes an extra
//!   [`Channel`] (e.g. joint angles `q1…qN` in rad) in file order.
//! * Lines starting with `#` are comments. Before the header, `# key = value` comments carry
//!   metadata that [`write_csv`] writes and [`read_csv`] restores: `ts`, `warmup_rows`,
//!   `source`, `finger`, `seed`, `design`, `plant` (an external plant), `partial` (a run that
//!   stopped early, and why). Files without them (measured data, other tools) are
//!   read the same way. Other tools skip them with `pandas.read_csv(f, comment="#")` or
//!   MATLAB `readtable(f, "CommentStyle", "#")`.
//! * Reading: this module reads the `#` preamble (the blank and comment lines before the
//!   header) itself and hands the rest to the [`csv`] crate, so quoted fields (`"t","u","y"`,
//!   `"0.5"`; a quoted `"1,5"` is one field), a UTF-8 byte-order mark, CRLF (or old Mac CR)
//!   line endings, blank lines and `#` comment lines between the rows are all read. Each
//!   field's text is parsed with Rust's `str::parse::<f64>`, so the exact-float guarantee
//!   below does not depend on the CSV layer.
//! * Writing: a column name holding a comma or a quote is written quoted (`"force, N"`), so
//!   it reads back as one column.
//! * Floats are written with Rust's shortest round-trip formatting (`{}`, or `{:e}` for very
//!   small or large magnitudes), so reading a written file gives back the identical `f64`s.
//! * Time must be strictly increasing with a constant step `ts` (relative tolerance 1e-6);
//!   `ts` is the `# ts` comment when present, else `(t_last − t_0)/(N − 1)`.
//!
//! # Timing and `held_before`
//!
//! softpid's convention (docs/architecture.md §3, MATLAB `iddata`): row k holds y(t_k) and
//! u_k, the input applied on [t_k, t_{k+1}). Files logged by PyBullet/SoMo hold in row k the
//! input held during (t_{k−1}, t_k] instead. With [`ReadOptions::held_before`] the input column
//! is shifted one row earlier on import: u_k := u_file[k+1]. The input of the file's first row
//! (held before t_0) is discarded, and the **last row is dropped**, because the input applied
//! after the last sample is not in the file. A file of N rows gives a dataset of N − 1 rows.
//!
//! # Errors
//!
//! Every error names the file, and the line (1-based, as an editor shows it, counting the
//! preamble) when one line is at fault, and the column when one field is: non-numeric, empty,
//! NaN or infinite values, rows with the wrong number of fields, a quoted field left open,
//! non-increasing or non-uniform time, missing or duplicate columns, empty files.

use std::borrow::Cow;
use std::path::Path;

use super::dataset::{Channel, Dataset, DatasetError, DatasetMeta};

/// How to read a dataset CSV file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadOptions {
    /// The file holds in row k the input held during (t_{k−1}, t_k] (PyBullet/SoMo logs): shift
    /// the input one row earlier and drop the last row (see the module docs).
    pub held_before: bool,
    /// Sample time in s. Required when the file has no `t` column (then t_k = k·ts); when the
    /// file has one, it must agree with the file's step (relative tolerance 1e-6).
    pub ts: Option<f64>,
    /// Warm-up duration in s to exclude from identification: the rows with
    /// t_k − t_0 < warmup_s. Overrides the file's `# warmup_rows` comment.
    pub warmup_s: Option<f64>,
}

/// Relative tolerance on the time step, the same as [`Dataset::validate`].
const TS_RTOL: f64 = 1e-6;

/// Read a dataset CSV file (format and `held_before` in the module docs).
///
/// Errors name `path` and the offending line.
pub fn read_csv(path: &Path, opts: &ReadOptions) -> Result<Dataset, DatasetError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| DatasetError::File {
        file: name.clone(),
        msg: format!("cannot read the file: {e}"),
    })?;
    let text = String::from_utf8(bytes).map_err(|e| DatasetError::File {
        file: name.clone(),
        msg: format!(
            "not a UTF-8 text file (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ),
    })?;
    let mut d = parse_csv_str(&text, &name, opts)?;
    if d.meta.source.is_empty() {
        d.meta.source = name;
    }
    Ok(d)
}

fn parse_err(file: &str, line: usize, msg: impl Into<String>) -> DatasetError {
    DatasetError::Parse {
        file: file.to_string(),
        line,
        msg: msg.into(),
    }
}

fn file_err(file: &str, msg: impl Into<String>) -> DatasetError {
    DatasetError::File {
        file: file.to_string(),
        msg: msg.into(),
    }
}

/// Metadata found in `# key = value` comments before the header.
#[derive(Default)]
struct Comments {
    ts: Option<(f64, usize)>,
    warmup_rows: Option<(usize, usize)>,
    meta: DatasetMeta,
}

fn parse_comment(
    c: &mut Comments,
    body: &str,
    file: &str,
    line: usize,
) -> Result<(), DatasetError> {
    let Some((key, value)) = body.split_once('=') else {
        return Ok(());
    };
    let (key, value) = (key.trim(), value.trim());
    match key {
        "ts" => {
            let v: f64 = value.parse().map_err(|_| {
                parse_err(
                    file,
                    line,
                    format!("comment `ts`: `{value}` is not a number"),
                )
            })?;
            c.ts = Some((v, line));
        }
        "warmup_rows" => {
            let v: usize = value.parse().map_err(|_| {
                parse_err(
                    file,
                    line,
                    format!("comment `warmup_rows`: `{value}` is not a row count"),
                )
            })?;
            c.warmup_rows = Some((v, line));
        }
        "seed" => {
            let v: u64 = value.parse().map_err(|_| {
                parse_err(
                    file,
                    line,
                    format!("comment `seed`: `{value}` is not a seed"),
                )
            })?;
            c.meta.seed = Some(v);
        }
        "source" => c.meta.source = value.to_string(),
        "finger" => c.meta.finger = Some(value.to_string()),
        "design" => c.meta.design = Some(value.to_string()),
        "plant" => c.meta.plant = Some(value.to_string()),
        "partial" => c.meta.partial = Some(value.to_string()),
        _ => {}
    }
    Ok(())
}

/// A number for messages: 12 significant digits, no trailing zeros.
fn short(v: f64) -> String {
    let s = format!("{v:.12e}");
    let parsed: f64 = s.parse().unwrap_or(v);
    format!("{parsed}")
}

fn clean_name(s: &str) -> String {
    unquote(s).to_string()
}

/// Parse dataset CSV text; `name` is used in error messages (a path, or e.g. `"<stdin>"`).
///
/// ```
/// use softpid::experiment::{parse_csv_str, ReadOptions};
/// let text = "t,u,y\n0,27.5,0\n0.01,25,0.5\n0.02,30,0.7\n";
/// let d = parse_csv_str(text, "inline.csv", &ReadOptions::default()).unwrap();
/// assert_eq!(d.u, vec![27.5, 25.0, 30.0]);
/// assert!((d.ts - 0.01).abs() < 1e-15);
///
/// // PyBullet/SoMo logs hold the previous input in each row: shift it, drop the last row.
/// let opts = ReadOptions { held_before: true, ..ReadOptions::default() };
/// let d = parse_csv_str(text, "inline.csv", &opts).unwrap();
/// assert_eq!(d.u, vec![25.0, 30.0]);
/// assert_eq!(d.y, vec![0.0, 0.5]);
///
/// let err = parse_csv_str("t,u,y\n0,1,x\n", "bad.csv", &ReadOptions::default()).unwrap_err();
/// assert_eq!(err.to_string(), "bad.csv:2: column `y`: `x` is not a number");
/// ```
pub fn parse_csv_str(text: &str, name: &str, opts: &ReadOptions) -> Result<Dataset, DatasetError> {
    let text = csv_text(text);
    let preamble = split_preamble(&text);
    let mut comments = Comments::default();
    for &(line_no, body) in &preamble.comments {
        parse_comment(&mut comments, body, name, line_no)?;
    }
    let mut header: Option<(usize, Vec<String>)> = None;
    // Columns as read; row → line number for error messages.
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let mut lines: Vec<usize> = Vec::new();

    for record in CsvRecords::new(&preamble) {
        let record = record.map_err(|e| e.into_dataset_error(name))?;
        let line_no = record.line;
        match &header {
            None => {
                if let Some(j) = record.multiline_field() {
                    return Err(parse_err(
                        name,
                        line_no,
                        format!(
                            "header column {}: a quoted name runs over several lines (a `\"` is not closed)",
                            j + 1
                        ),
                    ));
                }
                let names: Vec<String> = record.fields.iter().map(clean_name).collect();
                if names.len() == 1 && (record.text.contains(';') || record.text.contains('\t')) {
                    return Err(parse_err(
                        name,
                        line_no,
                        "the header has a single column; the file must be comma-separated",
                    ));
                }
                if let Some(j) = names.iter().position(String::is_empty) {
                    return Err(parse_err(
                        name,
                        line_no,
                        format!("header column {} has no name", j + 1),
                    ));
                }
                for (j, a) in names.iter().enumerate() {
                    if names[..j].iter().any(|b| b.eq_ignore_ascii_case(a)) {
                        return Err(parse_err(
                            name,
                            line_no,
                            format!("column `{a}` appears twice in the header"),
                        ));
                    }
                }
                let find = |c: &str| names.iter().position(|n| n.eq_ignore_ascii_case(c));
                let (it, iu, iy) = (find("t"), find("u"), find("y"));
                let missing: Vec<&str> = [("t", it), ("u", iu), ("y", iy)]
                    .iter()
                    .filter(|(c, i)| i.is_none() && !(*c == "t" && opts.ts.is_some()))
                    .map(|(c, _)| *c)
                    .collect();
                if !missing.is_empty() {
                    let quoted: Vec<String> = missing.iter().map(|c| format!("`{c}`")).collect();
                    let list = match quoted.split_last() {
                        Some((last, rest)) if !rest.is_empty() => {
                            format!("{} or {last}", rest.join(", "))
                        }
                        _ => quoted.join(""),
                    };
                    let hint = if it.is_none() && iy.is_none() && iu.is_some() {
                        " (this looks like a static map or table, not a time series)"
                    } else if it.is_none() {
                        " (give the sample time, e.g. --ts, to read a file without a time column)"
                    } else {
                        ""
                    };
                    return Err(parse_err(
                        name,
                        line_no,
                        format!(
                            "the header has no {list} column; a dataset needs columns t,u,y, found {}{hint}",
                            names.join(",")
                        ),
                    ));
                }
                cols = vec![Vec::new(); names.len()];
                header = Some((line_no, names));
            }
            Some((_, names)) => {
                if let Some(j) = record.multiline_field() {
                    let what = match names.get(j) {
                        Some(col) => format!("column `{col}`"),
                        None => format!("field {}", j + 1),
                    };
                    return Err(parse_err(
                        name,
                        line_no,
                        format!(
                            "{what}: a quoted value runs over several lines (a `\"` is not closed)"
                        ),
                    ));
                }
                if record.fields.len() != names.len() {
                    return Err(parse_err(
                        name,
                        line_no,
                        format!(
                            "{} fields, but the header names {} columns",
                            record.fields.len(),
                            names.len()
                        ),
                    ));
                }
                for (j, (f, col)) in record.fields.iter().zip(names).enumerate() {
                    let f = unquote(f);
                    if f.is_empty() {
                        return Err(parse_err(
                            name,
                            line_no,
                            format!("column `{col}`: empty value"),
                        ));
                    }
                    let v: f64 = f.parse().map_err(|_| {
                        parse_err(
                            name,
                            line_no,
                            format!("column `{col}`: `{f}` is not a number"),
                        )
                    })?;
                    if !v.is_finite() {
                        return Err(parse_err(
                            name,
                            line_no,
                            format!("column `{col}`: `{f}` is not a finite number"),
                        ));
                    }
                    cols[j].push(v);
                }
                lines.push(line_no);
            }
        }
    }

    let Some((_, names)) = header else {
        return Err(file_err(
            name,
            "the file is empty: expected a header line `t,u,y` and data rows",
        ));
    };
    let find = |c: &str| names.iter().position(|n| n.eq_ignore_ascii_case(c));
    let (it, iu, iy) = (find("t"), find("u"), find("y"));
    let (Some(iu), Some(iy)) = (iu, iy) else {
        return Err(file_err(name, "missing column `u` or `y`"));
    };
    let n_file = lines.len();
    if n_file == 0 {
        return Err(file_err(name, "the file has a header but no data rows"));
    }
    if n_file < 2 + usize::from(opts.held_before) {
        return Err(file_err(
            name,
            format!(
                "{n_file} data row(s); a dataset needs at least 2{}",
                if opts.held_before {
                    " (3 with held-before, which drops the last row)"
                } else {
                    ""
                }
            ),
        ));
    }

    if let Some(ts) = opts.ts
        && !(ts.is_finite() && ts > 0.0)
    {
        return Err(file_err(
            name,
            format!("sample time ts = {ts} s must be a positive number"),
        ));
    }
    let (t, ts) = match it {
        Some(it) => {
            let t = std::mem::take(&mut cols[it]);
            let span_ts = (t[n_file - 1] - t[0]) / (n_file - 1) as f64;
            // Check each step against the comment's ts, else the first step; the dataset's ts
            // is then the comment's, or the mean step (less round-off than any single one).
            let ts_ref = comments.ts.map(|(v, _)| v).unwrap_or(t[1] - t[0]);
            let ts = comments.ts.map(|(v, _)| v).unwrap_or(span_ts);
            if let Some((v, l)) = comments.ts
                && !(v.is_finite() && v > 0.0)
            {
                return Err(parse_err(
                    name,
                    l,
                    format!("comment `ts`: {v} is not a positive sample time"),
                ));
            }
            for k in 1..n_file {
                let step = t[k] - t[k - 1];
                if step <= 0.0 {
                    return Err(parse_err(
                        name,
                        lines[k],
                        format!(
                            "time does not increase: t = {} after t = {} on line {}",
                            t[k],
                            t[k - 1],
                            lines[k - 1]
                        ),
                    ));
                }
                if (step - ts_ref).abs() > TS_RTOL * ts_ref + 1e-9 * t[k].abs() {
                    return Err(parse_err(
                        name,
                        lines[k],
                        format!(
                            "time is not uniformly sampled: step {} s from the previous row, expected {} s",
                            short(step),
                            short(ts_ref)
                        ),
                    ));
                }
            }
            if let Some(given) = opts.ts
                && (given - ts).abs() > TS_RTOL * ts
            {
                return Err(file_err(
                    name,
                    format!(
                        "sample time ts = {given} s was given, but the file's t column steps by {ts} s"
                    ),
                ));
            }
            (t, ts)
        }
        None => {
            let ts = opts.ts.unwrap_or(f64::NAN);
            ((0..n_file).map(|k| k as f64 * ts).collect(), ts)
        }
    };

    let mut u = std::mem::take(&mut cols[iu]);
    let mut y = std::mem::take(&mut cols[iy]);
    let mut t = t;
    let mut channels: Vec<Channel> = names
        .iter()
        .zip(cols)
        .enumerate()
        .filter(|(j, _)| Some(*j) != it && *j != iu && *j != iy)
        .map(|(_, (n, values))| Channel {
            name: n.clone(),
            values,
        })
        .collect();

    if opts.held_before {
        u.remove(0);
        t.pop();
        y.pop();
        for c in &mut channels {
            c.values.pop();
        }
    }
    let n = t.len();

    let warmup = match (opts.warmup_s, comments.warmup_rows) {
        (Some(w), _) => {
            if !(w.is_finite() && w >= 0.0) {
                return Err(file_err(
                    name,
                    format!("warm-up of {w} s must be a non-negative number"),
                ));
            }
            t.iter()
                .take_while(|&&tk| tk - t[0] < w - 1e-9 * ts)
                .count()
        }
        (None, Some((rows, _))) => rows,
        (None, None) => 0,
    };
    if warmup >= n {
        let at = comments.warmup_rows.map(|(_, l)| l);
        let msg = format!("the warm-up of {warmup} rows leaves no data in a record of {n} rows");
        return Err(match (opts.warmup_s, at) {
            (None, Some(l)) => parse_err(name, l, msg),
            _ => file_err(name, msg),
        });
    }

    let d = Dataset {
        ts,
        t,
        u,
        y,
        channels,
        warmup,
        meta: comments.meta,
    };
    d.validate().map_err(|e| match e {
        // Rows before the held-before shift and after it share their line numbers.
        DatasetError::NonUniform { row, .. } if row < lines.len() => {
            parse_err(name, lines[row], e.to_string())
        }
        _ => file_err(name, e.to_string()),
    })?;
    Ok(d)
}

/// Format a float so that parsing it gives back the identical `f64` (shortest round trip),
/// in plain notation for ordinary magnitudes and scientific notation otherwise.
pub fn format_f64(v: f64) -> String {
    let mut s = String::new();
    push_f64(&mut s, v);
    s
}

/// Append [`format_f64`]`(v)` to `s` without an intermediate allocation.
fn push_f64(s: &mut String, v: f64) {
    use std::fmt::Write;
    let a = v.abs();
    // Writing into a String cannot fail.
    let _ = if a != 0.0 && !(1e-5..1e16).contains(&a) {
        write!(s, "{v:e}")
    } else {
        write!(s, "{v}")
    };
}

fn one_line(s: &str) -> String {
    s.replace(['\n', '\r'], " ")
}

/// The CSV text of a dataset: metadata comments, header `t,u,y,<channels>`, one row per sample
/// (see the module docs). Reading it back with [`parse_csv_str`] gives an identical dataset.
pub fn to_csv_string(d: &Dataset) -> String {
    let mut s = String::with_capacity(32 * d.len() * (3 + d.channels.len()));
    s.push_str("# softpid dataset\n");
    s.push_str(&format!("# ts = {}\n", format_f64(d.ts)));
    s.push_str(&format!("# warmup_rows = {}\n", d.warmup));
    if !d.meta.source.is_empty() {
        s.push_str(&format!("# source = {}\n", one_line(&d.meta.source)));
    }
    if let Some(f) = &d.meta.finger {
        s.push_str(&format!("# finger = {}\n", one_line(f)));
    }
    if let Some(seed) = d.meta.seed {
        s.push_str(&format!("# seed = {seed}\n"));
    }
    if let Some(design) = &d.meta.design {
        s.push_str(&format!("# design = {}\n", one_line(design)));
    }
    if let Some(plant) = &d.meta.plant {
        s.push_str(&format!("# plant = {}\n", one_line(plant)));
    }
    if let Some(partial) = &d.meta.partial {
        s.push_str(&format!("# partial = {}\n", one_line(partial)));
    }
    s.push_str("t,u,y");
    for c in &d.channels {
        s.push(',');
        push_name(&mut s, &c.name);
    }
    s.push('\n');
    for k in 0..d.len() {
        push_f64(&mut s, d.t[k]);
        s.push(',');
        push_f64(&mut s, d.u[k]);
        s.push(',');
        push_f64(&mut s, d.y[k]);
        for c in &d.channels {
            s.push(',');
            push_f64(&mut s, c.values[k]);
        }
        s.push('\n');
    }
    s
}

/// Append a column name as a CSV field: quoted, a `"` doubled, when it holds a comma or a
/// quote (a quoted header name such as `"force, N"` reads as one column).
fn push_name(s: &mut String, name: &str) {
    if name.contains([',', '"']) {
        s.push('"');
        s.push_str(&name.replace('"', "\"\""));
        s.push('"');
    } else {
        s.push_str(name);
    }
}

/// Write a dataset as CSV (see [`to_csv_string`]). The dataset is validated first; the file is
/// written to a temporary file in the same directory and renamed, so an existing file is
/// replaced only by a complete one.
pub fn write_csv(d: &Dataset, path: &Path) -> Result<(), DatasetError> {
    let name = path.display().to_string();
    d.validate()
        .map_err(|e| file_err(&name, format!("not written: {e}")))?;
    for c in &d.channels {
        // What reads back as another name: nothing, a line break, surrounding spaces or quotes
        // (the reader trims them).
        if c.name.is_empty() || c.name.contains(['\n', '\r']) || clean_name(&c.name) != c.name {
            return Err(file_err(
                &name,
                format!(
                    "not written: channel name `{}` cannot be a CSV column name",
                    c.name
                ),
            ));
        }
        if ["t", "u", "y"]
            .iter()
            .any(|r| r.eq_ignore_ascii_case(&c.name))
            || d.channels
                .iter()
                .filter(|o| o.name.eq_ignore_ascii_case(&c.name))
                .count()
                > 1
        {
            return Err(file_err(
                &name,
                format!("not written: channel name `{}` is used twice", c.name),
            ));
        }
    }
    write_atomic(path, to_csv_string(d).as_bytes())
}

/// Write `bytes` to `path` atomically ([`crate::fsio::write_atomic`]: temporary file in the
/// same directory, fsync, rename), so that `path` is never left half-written and an error
/// leaves any existing file untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), DatasetError> {
    crate::fsio::write_atomic(path, bytes).map_err(|e| {
        file_err(
            &path.display().to_string(),
            format!("cannot write the file: {}", e.source),
        )
    })
}

// ---------------------------------------------------------------------------------------------
// CSV reading shared with `sim::reference`: the `#` preamble by hand, the rest by the csv crate.

/// `text` ready for [`split_preamble`]: without a UTF-8 byte-order mark, a lone CR (old Mac
/// files) made a LF, and a comment line indented by spaces given its `#` first (the csv crate
/// sees a `#` only at the start of a line). Each change keeps the number of bytes, so byte
/// offsets and line numbers are the file's; the text is copied only when something changes.
pub(crate) fn csv_text(text: &str) -> Cow<'_, str> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let bytes = text.as_bytes();
    let lone_cr = |i: usize| bytes[i] == b'\r' && bytes.get(i + 1) != Some(&b'\n');
    if !(0..bytes.len()).any(lone_cr) && !text.split('\n').any(|l| comment_indent(l).is_some()) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    for piece in text.split_inclusive('\n') {
        let (body, end) = match piece.strip_suffix("\r\n") {
            Some(body) => (body, "\r\n"),
            None => match piece.strip_suffix('\n') {
                Some(body) => (body, "\n"),
                None => (piece, ""),
            },
        };
        for (k, line) in body.split('\r').enumerate() {
            if k > 0 {
                out.push('\n');
            }
            match comment_indent(line) {
                Some(k) => {
                    out.push('#');
                    out.push_str(&line[..k]);
                    out.push_str(&line[k + 1..]);
                }
                None => out.push_str(line),
            }
        }
        out.push_str(end);
    }
    Cow::Owned(out)
}

/// The indent of a comment line that starts with spaces before its `#`.
fn comment_indent(line: &str) -> Option<usize> {
    let rest = line.trim_start_matches([' ', '\t', '\x0b', '\x0c']);
    let k = line.len() - rest.len();
    (k > 0 && rest.starts_with('#')).then_some(k)
}

/// The start of a CSV text: the blank and `#` comment lines before the first record.
pub(crate) struct Preamble<'a> {
    /// The comment lines: 1-based line number and the text after the `#`, trimmed.
    pub(crate) comments: Vec<(usize, &'a str)>,
    /// The text from the first record on.
    pub(crate) rest: &'a str,
    /// The number of lines before `rest`: its first line is line `lines + 1` of the file.
    pub(crate) lines: usize,
}

/// Split off the preamble of a [`csv_text`]: every line that is blank or starts with `#`, up to
/// the first other line.
pub(crate) fn split_preamble(text: &str) -> Preamble<'_> {
    let mut comments = Vec::new();
    let (mut offset, mut lines) = (0, 0);
    for raw in text.split_inclusive('\n') {
        let line = raw.trim();
        if !line.is_empty() && !line.starts_with('#') {
            break;
        }
        if let Some(body) = line.strip_prefix('#') {
            comments.push((lines + 1, body.trim()));
        }
        offset += raw.len();
        lines += 1;
    }
    let (_, rest) = text.split_at(offset);
    Preamble {
        comments,
        rest,
        lines,
    }
}

/// Fields as written by spreadsheet tools: surrounding spaces and stray quotes removed (the csv
/// crate removes the quotes of a field that starts with one; `  "0.5"` keeps them).
pub(crate) fn unquote(s: &str) -> &str {
    s.trim().trim_matches('"').trim()
}

/// One CSV record after the preamble.
pub(crate) struct CsvRecord<'a> {
    /// The 1-based line of the file (preamble included) on which the record starts.
    pub(crate) line: usize,
    /// The fields, unquoted by the csv crate; [`unquote`] trims them (trimming here as well,
    /// with the csv crate's `Trim::All`, would double the time to read a file).
    pub(crate) fields: csv::StringRecord,
    /// The record's first line as written in the file, trimmed (for messages).
    pub(crate) text: &'a str,
}

impl CsvRecord<'_> {
    /// The first field holding a line break: a quoted field that runs over several lines, in
    /// numeric CSV almost always a `"` that is not closed.
    pub(crate) fn multiline_field(&self) -> Option<usize> {
        self.fields.iter().position(|f| f.contains(['\n', '\r']))
    }
}

/// An error of the csv crate itself, with the 1-based line where it was found (0: unknown).
pub(crate) struct CsvReadError {
    pub(crate) line: usize,
    pub(crate) msg: String,
}

impl CsvReadError {
    fn into_dataset_error(self, file: &str) -> DatasetError {
        if self.line == 0 {
            file_err(file, self.msg)
        } else {
            parse_err(file, self.line, self.msg)
        }
    }
}

/// The records after a [`Preamble`], read by the csv crate: quotes removed, CRLF or LF line
/// ends, blank (also all-space) lines and `#` comment lines skipped. Rows may
/// have any number of fields; the caller checks the count and names the line.
pub(crate) struct CsvRecords<'a> {
    reader: csv::Reader<&'a [u8]>,
    rest: &'a str,
    lines_before: usize,
    done: bool,
}

impl<'a> CsvRecords<'a> {
    /// Read the records of `preamble.rest`.
    pub(crate) fn new(preamble: &Preamble<'a>) -> Self {
        let reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .comment(Some(b'#'))
            .from_reader(preamble.rest.as_bytes());
        Self {
            reader,
            rest: preamble.rest,
            lines_before: preamble.lines,
            done: false,
        }
    }
}

impl<'a> Iterator for CsvRecords<'a> {
    type Item = Result<CsvRecord<'a>, CsvReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        let to_usize = |v: u64| usize::try_from(v).unwrap_or(usize::MAX);
        while !self.done {
            let mut fields = csv::StringRecord::new();
            match self.reader.read_record(&mut fields) {
                Ok(true) => {}
                Ok(false) => {
                    self.done = true;
                    break;
                }
                Err(e) => {
                    self.done = true;
                    let line = e
                        .position()
                        .map_or(0, |p| to_usize(p.line()).saturating_add(self.lines_before));
                    let msg = match e.kind() {
                        csv::ErrorKind::Utf8 { err, .. } => {
                            format!("field {} is not UTF-8 text", err.field() + 1)
                        }
                        _ => "the CSV text cannot be read".to_string(),
                    };
                    return Some(Err(CsvReadError { line, msg }));
                }
            }
            // A blank line of spaces is a record of one empty field (the csv crate skips only
            // empty lines).
            if fields.len() == 1 && fields.get(0).is_some_and(|f| f.trim().is_empty()) {
                continue;
            }
            // The record's position is where the reader stopped after the previous record:
            // before the blank and comment lines the csv crate skipped, and before the `\n` of a
            // CRLF. Skip them the same way to find the line the record starts on.
            let (byte, line) = fields
                .position()
                .map_or((0, 1), |p| (to_usize(p.byte()), to_usize(p.line())));
            let (start, newlines) = record_start(self.rest.as_bytes(), byte);
            let text = self
                .rest
                .get(start..)
                .and_then(|s| s.lines().next())
                .unwrap_or("")
                .trim();
            return Some(Ok(CsvRecord {
                line: line + newlines + self.lines_before,
                fields,
                text,
            }));
        }
        None
    }
}

/// From byte `i`, skip what the csv crate skips before a record (line ends, `#` comment
/// lines): the record's first byte and the number of `\n` skipped.
fn record_start(bytes: &[u8], mut i: usize) -> (usize, usize) {
    let mut newlines = 0;
    while let Some(&b) = bytes.get(i) {
        match b {
            b'\n' => {
                newlines += 1;
                i += 1;
            }
            b'\r' => i += 1,
            b'#' => match bytes[i..].iter().position(|&c| c == b'\n') {
                Some(k) => {
                    newlines += 1;
                    i += k + 1;
                }
                None => return (bytes.len(), newlines),
            },
            _ => break,
        }
    }
    (i, newlines)
}
