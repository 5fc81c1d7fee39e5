//! Regenerates `src/registry/table.rs`, the static table of Ipopt's options,
//! from the Ipopt this crate links:
//!
//! ```text
//! cargo run -p colloc-ipopt --example option_table > solvers/ipopt/src/registry/table.rs
//! ```
//!
//! (run from the workspace root; extra option names to ask about may follow
//! the command, as `-- name1 name2`).
//!
//! How: a child process (this program, argument `dump`) runs Ipopt once with
//! `print_options_documentation yes`, which lists every documented option.
//! Ipopt 3.11 does not list its "Undocumented" category (`sb`, ...), so the
//! names asked about are the documented ones, the ones already in the table,
//! and any given on the command line. A second child (argument `probe`) sets
//! each of these names with a value of the wrong type (or an impossible
//! setting), which makes Ipopt print that option's full description: type,
//! range or settings, and default. Names Ipopt does not know are dropped.
//! Children are used because Ipopt prints to the C stdout, which a process
//! cannot easily read back itself.
//!
//! Numbers are as Ipopt prints them (`%g`, six significant digits): a range
//! end such as `0.5` or `1e-08` is exact, and Ipopt's own check still runs at
//! solve time.

use std::collections::{BTreeMap, BTreeSet};
use std::ffi::CString;
use std::process::Command;

use ipopt_sys as sys;

/// The impossible setting used to make Ipopt describe a string option.
const PROBE: &str = "\u{1}colloc-probe";

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("dump") => dump(),
        Some("probe") => probe(&args[1..]),
        _ => generate(&args),
    }
}

fn run_child(args: &[&str]) -> String {
    let exe = std::env::current_exe().expect("path of this program");
    let out = Command::new(exe)
        .args(args)
        .output()
        .expect("run the child process");
    assert!(out.status.success(), "child {args:?} failed: {out:?}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn generate(extra: &[String]) {
    let doc = run_child(&["dump"]);
    let version = doc
        .lines()
        .find_map(|l| l.strip_prefix("This is Ipopt version "))
        .and_then(|rest| rest.split(',').next())
        .expect("Ipopt's banner with its version")
        .to_string();
    let mut names: BTreeSet<String> = documented_names(&doc);
    names.extend(
        colloc_ipopt::option_specs()
            .iter()
            .map(|s| s.name.to_string()),
    );
    names.extend(extra.iter().cloned());
    let mut args = vec!["probe"];
    args.extend(names.iter().map(String::as_str));
    let described = parse_descriptions(&run_child(&args));
    let dropped: Vec<&String> = names
        .iter()
        .filter(|n| !described.contains_key(*n))
        .collect();
    if !dropped.is_empty() {
        eprintln!("not registered in this Ipopt (dropped): {dropped:?}");
    }
    eprintln!("{} options from Ipopt {version}", described.len());
    print!("{}", render(&version, &described));
}

/// Names of the options listed by `print_options_documentation` (the text
/// before Ipopt's banner): lines that start with a name followed by a range
/// or a quoted default.
fn documented_names(doc: &str) -> BTreeSet<String> {
    doc.lines()
        .take_while(|l| !l.starts_with("This is Ipopt version"))
        .filter_map(|l| {
            let name = l.split_whitespace().next()?;
            let rest = l[name.len()..].trim_start();
            let is_name = name
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
            let looks = rest.starts_with('(')
                || rest.starts_with('-')
                || rest.starts_with(|c: char| c.is_ascii_digit());
            (is_name && looks && !l.starts_with(' ')).then(|| name.to_string())
        })
        .collect()
}

/// What Ipopt's `OutputDescription` printed for one option.
enum Described {
    Number(String, String, String, String, String),
    Integer(String, String, String),
    Str(Vec<String>, String),
}

/// Parses the `### name (Type) ###` blocks Ipopt prints for a rejected value.
fn parse_descriptions(text: &str) -> BTreeMap<String, Described> {
    let mut out = BTreeMap::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        let Some(head) = line
            .strip_prefix("### ")
            .and_then(|h| h.strip_suffix(" ###"))
        else {
            continue;
        };
        let (name, ty) = head.split_once(" (").expect("### name (Type) ###");
        let ty = ty.trim_end_matches(')');
        // Skip "Category:" and "Description:" (which may wrap).
        let body: Vec<&str> =
            std::iter::from_fn(|| lines.next_if(|l| !l.starts_with("###"))).collect();
        let d = match ty {
            "Real Number" => parse_number(&body),
            "Integer" => parse_integer(&body),
            "String" => parse_string(&body),
            other => panic!("option {name}: unknown type {other}"),
        };
        out.insert(name.to_string(), d);
    }
    out
}

/// The range line: `LO <|<= (DEFAULT) <|<= HI`.
fn range_line<'a>(body: &[&'a str]) -> Vec<&'a str> {
    body.iter()
        .rev()
        .map(|l| l.split_whitespace().collect::<Vec<_>>())
        .find(|w| w.len() == 5 && w[2].starts_with('(') && w[2].ends_with(')'))
        .expect("a range line")
}

fn parse_number(body: &[&str]) -> Described {
    let w = range_line(body);
    let default = w[2].trim_matches(|c| c == '(' || c == ')');
    Described::Number(
        w[0].into(),
        w[1].into(),
        default.into(),
        w[3].into(),
        w[4].into(),
    )
}

fn parse_integer(body: &[&str]) -> Described {
    let w = range_line(body);
    let default = w[2].trim_matches(|c| c == '(' || c == ')');
    Described::Integer(w[0].into(), default.into(), w[4].into())
}

fn parse_string(body: &[&str]) -> Described {
    let start = body
        .iter()
        .position(|l| *l == "Valid Settings:")
        .expect("Valid Settings:");
    let mut choices = Vec::new();
    let mut default = None;
    for l in &body[start + 1..] {
        if let Some(v) = l.strip_prefix('\t') {
            choices.push(v.split(" (").next().unwrap_or(v).to_string());
        } else if let Some(d) = l.strip_prefix("Default: ") {
            default = Some(d.trim_matches('"').to_string());
            break;
        }
    }
    Described::Str(choices, default.expect("Default:"))
}

fn num(s: &str) -> String {
    let v: f64 = s.parse().unwrap_or_else(|_| panic!("number {s:?}"));
    format!("{v:?}")
}

fn bound(value: &str, op: &str) -> String {
    if value.ends_with("inf") {
        "Unbounded".into()
    } else if op == "<" {
        format!("Strict({})", num(value))
    } else {
        format!("Inclusive({})", num(value))
    }
}

fn int_bound(value: &str) -> String {
    if value.ends_with("inf") {
        "None".into()
    } else {
        format!("Some({value})")
    }
}

fn kind(d: &Described) -> String {
    match d {
        Described::Number(lo, op_lo, def, op_hi, hi) => format!(
            "Number {{ lower: {}, upper: {}, default: {} }}",
            bound(lo, op_lo),
            bound(hi, op_hi),
            num(def)
        ),
        Described::Integer(lo, def, hi) => format!(
            "Integer {{ lower: {}, upper: {}, default: {def} }}",
            int_bound(lo),
            int_bound(hi)
        ),
        Described::Str(choices, def) if choices.iter().any(|c| c == "*") => {
            format!("AnyString {{ default: {def:?} }}")
        }
        Described::Str(choices, def) => format!(
            "Choice {{ choices: &[{}], default: {def:?} }}",
            choices
                .iter()
                .map(|c| format!("{c:?}"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn render(version: &str, described: &BTreeMap<String, Described>) -> String {
    let mut s = String::new();
    s.push_str(
        "// @generated by the example `option_table` from the Ipopt this crate links;\n\
         // regenerate (from the workspace root) with\n\
         //   cargo run -p colloc-ipopt --example option_table > solvers/ipopt/src/registry/table.rs\n\
         // Do not edit by hand.\n\n\
         use super::Bound::*;\n\
         use super::OptionKind::*;\n\
         use super::OptionSpec;\n\n",
    );
    s.push_str(&format!(
        "pub(super) const IPOPT_VERSION: &str = {version:?};\n\n"
    ));
    s.push_str(
        "/// Sorted by name.\n#[rustfmt::skip]\npub(super) static OPTIONS: &[OptionSpec] = &[\n",
    );
    for (name, d) in described {
        s.push_str(&format!(
            "    OptionSpec {{ name: {name:?}, kind: {} }},\n",
            kind(d)
        ));
    }
    s.push_str("];\n\n/// The names of the integer options, sorted.\n#[rustfmt::skip]\npub(super) const INTEGER_NAMES: &[&str] = &[\n");
    for (name, d) in described {
        if matches!(d, Described::Integer(..)) {
            s.push_str(&format!("    {name:?},\n"));
        }
    }
    s.push_str("];\n");
    s
}

// ---------------------------------------------------------------------------
// The children: raw Ipopt calls (this program cannot use the wrapper, whose
// option check needs the table being made).
// ---------------------------------------------------------------------------

/// Creates a problem for min x^2 on [-1, 1] (no constraints).
fn problem() -> sys::CNLP_ProblemPtr {
    let mut p: sys::CNLP_ProblemPtr = std::ptr::null_mut();
    // SAFETY: every callback is given and valid for the problem's life.
    let status = unsafe {
        sys::cnlp_create_problem(
            &mut p,
            0,
            Some(sizes),
            Some(init),
            Some(bounds),
            Some(eval_f),
            Some(eval_g),
            Some(eval_grad_f),
            Some(eval_jac_g),
            Some(eval_h),
            None,
        )
    };
    assert!(status == sys::CNLP_CreateProblemStatus_CNLP_SUCCESS && !p.is_null());
    p
}

fn c(s: &str) -> CString {
    CString::new(s).expect("no NUL in option names")
}

/// Prints Ipopt's documentation of every documented option, then its banner.
fn dump() {
    let p = problem();
    // SAFETY: p is a live problem; the strings outlive the calls.
    unsafe {
        for (k, v) in [
            ("option_file_name", ""),
            ("print_options_documentation", "yes"),
        ] {
            assert!(sys::cnlp_add_str_option(p, c(k).as_ptr(), c(v).as_ptr()) != 0);
        }
        assert!(sys::cnlp_add_int_option(p, c("max_iter").as_ptr(), 0) != 0);
        sys::cnlp_solve(p, std::ptr::null_mut());
        sys::cnlp_free_problem(p);
    }
}

/// Makes Ipopt describe each named option (or say it does not know it).
fn probe(names: &[String]) {
    let p = problem();
    let probe = c(PROBE);
    for name in names {
        let key = c(name);
        // SAFETY: p is a live problem; the strings outlive the calls.
        unsafe {
            // A wrong type or an impossible setting prints the description;
            // only a free-form string option accepts PROBE silently, and then
            // a number (the wrong type) makes Ipopt describe it.
            if sys::cnlp_add_str_option(p, key.as_ptr(), probe.as_ptr()) != 0 {
                sys::cnlp_add_num_option(p, key.as_ptr(), 0.0);
            }
        }
    }
    // SAFETY: created above, freed once.
    unsafe { sys::cnlp_free_problem(p) };
}

/// Ipopt callback `sizes` of the one-variable problem.
///
/// # Safety
/// Called by Ipopt only, with pointers valid for the sizes given in `sizes`
/// (one variable, no constraints, one Hessian entry).
unsafe extern "C" fn sizes(
    n: *mut sys::CNLP_Index,
    m: *mut sys::CNLP_Index,
    nnz_jac: *mut sys::CNLP_Index,
    nnz_h: *mut sys::CNLP_Index,
    _: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    (*n, *m, *nnz_jac, *nnz_h) = (1, 0, 0, 1);
    1
}

/// Ipopt callback `init` of the one-variable problem.
///
/// # Safety
/// Called by Ipopt only, with pointers valid for the sizes given in `sizes`
/// (one variable, no constraints, one Hessian entry).
#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn init(
    _: sys::CNLP_Index,
    init_x: sys::CNLP_Bool,
    x: *mut sys::CNLP_Number,
    init_z: sys::CNLP_Bool,
    z_l: *mut sys::CNLP_Number,
    z_u: *mut sys::CNLP_Number,
    _: sys::CNLP_Index,
    _: sys::CNLP_Bool,
    _: *mut sys::CNLP_Number,
    _: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    if init_x != 0 {
        *x = 0.5;
    }
    if init_z != 0 {
        (*z_l, *z_u) = (0.0, 0.0);
    }
    1
}

/// Ipopt callback `bounds` of the one-variable problem.
///
/// # Safety
/// Called by Ipopt only, with pointers valid for the sizes given in `sizes`
/// (one variable, no constraints, one Hessian entry).
unsafe extern "C" fn bounds(
    _: sys::CNLP_Index,
    x_l: *mut sys::CNLP_Number,
    x_u: *mut sys::CNLP_Number,
    _: sys::CNLP_Index,
    _: *mut sys::CNLP_Number,
    _: *mut sys::CNLP_Number,
    _: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    (*x_l, *x_u) = (-1.0, 1.0);
    1
}

/// Ipopt callback `eval_f` of the one-variable problem.
///
/// # Safety
/// Called by Ipopt only, with pointers valid for the sizes given in `sizes`
/// (one variable, no constraints, one Hessian entry).
unsafe extern "C" fn eval_f(
    _: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _: sys::CNLP_Bool,
    f: *mut sys::CNLP_Number,
    _: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    *f = *x * *x;
    1
}

/// Ipopt callback `eval_grad_f` of the one-variable problem.
///
/// # Safety
/// Called by Ipopt only, with pointers valid for the sizes given in `sizes`
/// (one variable, no constraints, one Hessian entry).
unsafe extern "C" fn eval_grad_f(
    _: sys::CNLP_Index,
    x: *const sys::CNLP_Number,
    _: sys::CNLP_Bool,
    g: *mut sys::CNLP_Number,
    _: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    *g = 2.0 * *x;
    1
}

/// Ipopt callback `eval_g` of the one-variable problem.
///
/// # Safety
/// Called by Ipopt only, with pointers valid for the sizes given in `sizes`
/// (one variable, no constraints, one Hessian entry).
unsafe extern "C" fn eval_g(
    _: sys::CNLP_Index,
    _: *const sys::CNLP_Number,
    _: sys::CNLP_Bool,
    _: sys::CNLP_Index,
    _: *mut sys::CNLP_Number,
    _: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    1
}

/// Ipopt callback `eval_jac_g` of the one-variable problem.
///
/// # Safety
/// Called by Ipopt only, with pointers valid for the sizes given in `sizes`
/// (one variable, no constraints, one Hessian entry).
#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn eval_jac_g(
    _: sys::CNLP_Index,
    _: *const sys::CNLP_Number,
    _: sys::CNLP_Bool,
    _: sys::CNLP_Index,
    _: sys::CNLP_Index,
    _: *mut sys::CNLP_Index,
    _: *mut sys::CNLP_Index,
    _: *mut sys::CNLP_Number,
    _: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    1
}

/// Ipopt callback `eval_h` of the one-variable problem.
///
/// # Safety
/// Called by Ipopt only, with pointers valid for the sizes given in `sizes`
/// (one variable, no constraints, one Hessian entry).
#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn eval_h(
    _: sys::CNLP_Index,
    _: *const sys::CNLP_Number,
    _: sys::CNLP_Bool,
    obj_factor: sys::CNLP_Number,
    _: sys::CNLP_Index,
    _: *const sys::CNLP_Number,
    _: sys::CNLP_Bool,
    _: sys::CNLP_Index,
    i_row: *mut sys::CNLP_Index,
    j_col: *mut sys::CNLP_Index,
    values: *mut sys::CNLP_Number,
    _: sys::CNLP_UserDataPtr,
) -> sys::CNLP_Bool {
    if values.is_null() {
        (*i_row, *j_col) = (0, 0);
    } else {
        *values = 2.0 * obj_factor;
    }
    1
}
