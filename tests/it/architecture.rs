//! The invariants of ARCHITECTURE.md that are absences, held by reading the source tree.

use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.rs` file under `dir` (relative to the repository root), recursively.
fn rust_files(dir: &str) -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "rs") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&root().join(dir), &mut out);
    assert!(!out.is_empty(), "no Rust files under {dir}");
    out
}

/// Lines of code (comments stripped) of `file` that contain `needle`.
fn code_lines_with(file: &Path, needle: &str) -> Vec<String> {
    let text = std::fs::read_to_string(file).unwrap();
    text.lines()
        .filter(|l| {
            let code = l.split("//").next().unwrap_or("");
            code.contains(needle)
        })
        .map(|l| format!("{}: {}", file.strip_prefix(root()).unwrap().display(), l.trim()))
        .collect()
}

fn offenders(dirs: &[&str], needles: &[&str], except: &[&str]) -> Vec<String> {
    let mut found = Vec::new();
    for dir in dirs {
        for file in rust_files(dir) {
            let rel = file.strip_prefix(root()).unwrap().to_string_lossy().to_string();
            if except.iter().any(|e| rel.starts_with(e)) {
                continue;
            }
            for needle in needles {
                found.extend(code_lines_with(&file, needle));
            }
        }
    }
    found
}

#[test]
fn the_simulator_and_the_exact_analysis_never_call_the_solver() {
    let found = offenders(&["src/sim", "src/delay", "src/falsify"], &["lmi::", "use lmi", "clarabel"], &[]);
    assert!(found.is_empty(), "src/sim, src/delay and src/falsify must not use lmi or clarabel:\n{}", found.join("\n"));
}

#[test]
fn only_the_command_line_uses_clap_and_anyhow() {
    let found = offenders(&["src", "lmi/src", "lapack-faer/src"], &["clap", "anyhow"], &["src/cli/", "src/main.rs"]);
    assert!(found.is_empty(), "clap and anyhow belong to src/cli and src/main.rs:\n{}", found.join("\n"));
}

#[test]
fn lmi_knows_nothing_about_vehicles_or_graphs() {
    let found = offenders(&["lmi/src"], &["uuvlmi", "Graph", "Gains", "Vehicle", "theorem"], &[]);
    assert!(found.is_empty(), "lmi must stay generic:\n{}", found.join("\n"));
}

#[test]
fn only_svec_writes_the_square_root_of_two() {
    // canon.rs's tests spell one hand-derived fixture out.
    let found =
        offenders(&["src", "lmi/src"], &["SQRT_2", "FRAC_1_SQRT_2", "2f64.sqrt", "2.0f64.sqrt", "2.0_f64.sqrt"], &["lmi/src/svec.rs"]);
    let found: Vec<String> = found.into_iter().filter(|l| !l.starts_with("lmi/src/canon.rs")).collect();
    assert!(found.is_empty(), "Clarabel's PSD-triangle scaling belongs to lmi/src/svec.rs:\n{}", found.join("\n"));
}

#[test]
fn library_outcomes_hold_no_untyped_json() {
    // The scenario file's private `graph`/`gains`/`vehicle` fields are "a path or an inline
    // object" while parsing; nothing else in the library holds or returns a JSON value.
    let found = offenders(&["src", "lmi/src"], &["serde_json::Value", "serde_json::json!", "json!("], &["src/cli/", "src/sim/scenario.rs"]);
    assert!(found.is_empty(), "library types are typed and serialize themselves:\n{}", found.join("\n"));
    let scenario = code_lines_with(&root().join("src/sim/scenario.rs"), "pub ");
    assert!(scenario.iter().all(|l| !l.contains("Value")), "a public scenario item holds a JSON value:\n{}", scenario.join("\n"));
}

#[test]
fn the_command_line_only_parses_and_renders() {
    // The command line reaches the library through the application layer, the renderer and the
    // model types a request is built from; it names no module that computes.
    let allowed = [
        "uuvlmi::app",
        "uuvlmi::Render",
        "uuvlmi::render",
        "uuvlmi::json",
        "uuvlmi::DEFAULT_PHI_SQ_MAX",
        "uuvlmi::Graph",
        "uuvlmi::Gains",
        "uuvlmi::{Gains, Graph}",
    ];
    let mut found = Vec::new();
    for file in rust_files("src/cli").into_iter().chain([root().join("src/main.rs")]) {
        for line in code_lines_with(&file, "uuvlmi::") {
            let code = line.split_once(": ").map_or(line.as_str(), |(_, c)| c);
            let mut rest = code;
            while let Some(at) = rest.find("uuvlmi::") {
                let tail = &rest[at..];
                if !allowed.iter().any(|a| tail.starts_with(a)) {
                    found.push(line.clone());
                }
                rest = &tail["uuvlmi::".len()..];
            }
        }
        for needle in ["lmi::", "clarabel", "rayon", "nalgebra", "faer"] {
            found.extend(code_lines_with(&file, needle).into_iter().filter(|l| !l.contains("uuvlmi::")));
        }
    }
    assert!(found.is_empty(), "src/cli calls the app layer and renders; it names nothing that computes:\n{}", found.join("\n"));
}

#[test]
fn the_library_root_is_a_facade_over_folders() {
    // lib.rs declares one private module per concern, each a folder (report.rs, the one
    // certificate type, is the exception), and re-exports what users call; no code lives there.
    // `app`, the jobs, is the one public module.
    let lib = std::fs::read_to_string(root().join("src/lib.rs")).unwrap();
    let code: String = lib.lines().filter(|l| !l.trim_start().starts_with("//") && !l.starts_with("#![")).collect::<Vec<_>>().join(" ");
    let mut modules = Vec::new();
    for statement in code.split(';').map(str::trim).filter(|s| !s.is_empty()) {
        if let Some(name) = statement.strip_prefix("pub mod ") {
            assert_eq!(name, "app", "src/lib.rs exposes a module instead of re-exporting from it: {statement}");
            modules.push(name.to_string());
        } else if let Some(name) = statement.strip_prefix("mod ") {
            modules.push(name.to_string());
        } else {
            let re_export = statement.starts_with("pub use ") && !statement.contains("::*");
            assert!(re_export, "src/lib.rs holds only module declarations and named re-exports, found: {statement}");
        }
    }
    for m in &modules {
        let folder = root().join("src").join(m).join("mod.rs").exists();
        assert!(folder || m == "report", "src/{m}.rs is a flat module beside lib.rs: give its concern a folder");
    }
    // Inside the certificate folders every file is private behind its mod.rs's re-exports.
    for folder in ["lkf", "varying", "falsify", "search", "model", "delay", "render"] {
        let text = std::fs::read_to_string(root().join("src").join(folder).join("mod.rs")).unwrap();
        let public: Vec<&str> = text.lines().filter(|l| l.starts_with("pub mod ") && *l != "pub mod json;").collect();
        assert!(public.is_empty(), "src/{folder}/mod.rs exposes its files instead of re-exporting: {public:?}");
    }
}

#[test]
fn the_repository_cites_nothing_outside_itself() {
    let mut found = Vec::new();
    for dir in ["src", "lmi/src", "lapack-faer/src", "examples", "tests", "docs"] {
        let mut stack = vec![root().join(dir)];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|x| x == "rs" || x == "md" || x == "json") {
                    let text = std::fs::read_to_string(&p).unwrap();
                    // Spelled in two pieces so this file does not cite itself.
                    for needle in [concat!("DESIGN", ".md"), concat!("../", "shared/seeds")] {
                        if text.contains(needle) {
                            found.push(format!("{}: {needle}", p.display()));
                        }
                    }
                }
            }
        }
    }
    assert!(found.is_empty(), "cite docs/ instead:\n{}", found.join("\n"));
}

#[test]
fn every_cited_test_file_exists() {
    let mut missing = Vec::new();
    let mut files: Vec<PathBuf> = ["README.md", "ARCHITECTURE.md"].iter().map(|f| root().join(f)).collect();
    files.extend(std::fs::read_dir(root().join("docs")).unwrap().map(|e| e.unwrap().path()).filter(|p| p.is_file()));
    for dir in ["src", "lmi/src", "examples"] {
        files.extend(rust_files(dir));
    }
    for file in files {
        let text = std::fs::read_to_string(&file).unwrap();
        let tokens = text.split(|c: char| !(c.is_ascii_alphanumeric() || matches!(c, '/' | '_' | '.' | '-')));
        for name in tokens.map(|t| t.trim_end_matches('.')).filter(|t| t.contains("tests/it/") && t.ends_with(".rs")) {
            if !root().join(name).exists() {
                missing.push(format!("{}: {name}", file.display()));
            }
        }
    }
    assert!(missing.is_empty(), "cited test files that do not exist:\n{}", missing.join("\n"));
}

#[test]
fn outcomes_name_their_kinds_by_type_not_by_string() {
    // A field that says which of a few kinds something is (a method, an objective, a status, a
    // source) is an enum whose name() is its JSON word (report::named_kinds), so a renderer or a
    // caller cannot compare it with a misspelt string. Prose fields (`covers`, `functional`,
    // `refinement`, sources described in words) stay strings.
    let kind_fields = ["method", "methods", "objective", "kind", "upper_kind", "status", "rate", "axis", "formulation", "on", "spacing"];
    let mut found = Vec::new();
    for dir in ["src/app", "src/lkf", "src/varying", "src/delay", "src/robust", "src/sim", "src/paper", "src/adaptive"] {
        for file in rust_files(dir) {
            let text = std::fs::read_to_string(&file).unwrap();
            for line in text.lines().map(str::trim) {
                let Some(rest) = line.strip_prefix("pub ") else { continue };
                let Some((name, ty)) = rest.split_once(": ") else { continue };
                let stringly =
                    ty.starts_with("&'static str") || ty.starts_with("Option<&'static str>") || ty.starts_with("Vec<&'static str>");
                // Prose, not kinds: what a search maximized and how a value was measured, in
                // words; the switching design's one objective; the human table's row label.
                let prose = [
                    ("src/app/design/report.rs", "objective"),
                    ("src/app/measured.rs", "method"),
                    ("src/app/switching_design.rs", "objective"),
                    ("src/app/margin.rs", "method"),
                ];
                let path = file.strip_prefix(root()).unwrap_or(&file).to_string_lossy().into_owned();
                if stringly && kind_fields.contains(&name) && !prose.contains(&(path.as_str(), name)) {
                    found.push(format!("{}: {line}", file.display()));
                }
            }
        }
    }
    assert!(found.is_empty(), "kind fields as strings (make them enums with report::named_kinds):\n{}", found.join("\n"));
}

#[test]
fn no_two_public_types_share_a_name() {
    // A name means one thing across the crates (`MaxDelay` was both the LKF's and Theorem 2's).
    let mut seen: std::collections::BTreeMap<String, Vec<String>> = std::collections::BTreeMap::new();
    for dir in ["src", "lmi/src", "lapack-faer/src"] {
        for file in rust_files(dir) {
            let text = std::fs::read_to_string(&file).unwrap();
            for line in text.lines().map(str::trim) {
                let rest = ["pub struct ", "pub enum ", "pub trait ", "pub type "].iter().find_map(|p| line.strip_prefix(p));
                if let Some(name) = rest.and_then(|r| r.split(|c: char| !c.is_alphanumeric() && c != '_').next()) {
                    seen.entry(name.to_string()).or_default().push(file.display().to_string());
                }
            }
        }
    }
    let twice: Vec<String> = seen.iter().filter(|(_, f)| f.len() > 1).map(|(n, f)| format!("{n}: {}", f.join(", "))).collect();
    assert!(twice.is_empty(), "public types with the same name:\n{}", twice.join("\n"));
}
