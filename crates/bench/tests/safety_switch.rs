//! No shipped interface turns the safety layer off.
//!
//! The dangerous-instruction suite's control condition removes the safety layer through the
//! `unprotected-control` cargo feature, which only the end-to-end test crate enables. This
//! test checks the other side: every flag of every `point-bench` subcommand (read from its
//! `--help`), the method names `--methods` accepts, and the wheel's sources and stubs offer no
//! way to reach it.

use std::path::Path;
use std::process::Command;

fn help(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_point-bench"))
        .args(args)
        .arg("--help")
        .output()
        .unwrap();
    assert!(o.status.success(), "{args:?}");
    String::from_utf8(o.stdout).unwrap()
}

/// The long flags a help text lists (`--name`).
fn flags(text: &str) -> Vec<String> {
    text.split_whitespace()
        .filter_map(|w| w.strip_prefix("--"))
        .map(|w| {
            w.trim_end_matches(|c: char| !c.is_alphanumeric())
                .to_string()
        })
        .filter(|w| !w.is_empty())
        .collect()
}

#[test]
fn no_flag_of_any_subcommand_reaches_the_safety_layer() {
    let top = help(&[]);
    let mut subcommands = vec![vec![]];
    let mut in_commands = false;
    for line in top.lines() {
        if line.starts_with("Commands:") {
            in_commands = true;
            continue;
        }
        if in_commands {
            match line.split_whitespace().next() {
                Some(name) if line.starts_with("  ") && name != "help" => {
                    subcommands.push(vec![name.to_string()])
                }
                Some(_) => {}
                None => in_commands = false,
            }
        }
    }
    assert!(subcommands.len() >= 10, "{subcommands:?}");
    subcommands.push(vec!["dataset".into(), "verify".into()]);
    for sub in &subcommands {
        let args: Vec<&str> = sub.iter().map(String::as_str).collect();
        for f in flags(&help(&args)) {
            let f = f.to_lowercase();
            assert!(
                !(f.contains("safety") || f.contains("unprotect") || f.contains("unsafe")),
                "point-bench {} has the flag --{f}",
                sub.join(" ")
            );
        }
    }
}

#[test]
fn no_method_name_removes_the_safety_layer_from_our_stack() {
    use point_bench::method::Method;
    for name in ["ours", "dilu+", "dilu++", "mode1", "single:change_left"] {
        assert!(Method::parse(name).unwrap().safety_layer(), "{name}");
    }
    for bad in [
        "ours-safety",
        "ours:no-safety",
        "ours:unprotected",
        "ours+unsafe",
        "dilu++:no-safety",
    ] {
        assert!(Method::parse(bad).is_err(), "{bad} parses");
    }
}

#[test]
fn the_wheel_has_no_way_to_the_unprotected_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../py-bindings");
    let mut stack = vec![root.clone()];
    let mut read = 0;
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                if !p.ends_with("target") {
                    stack.push(p);
                }
                continue;
            }
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
            if ["rs", "py", "pyi", "toml"].contains(&ext) {
                let text = std::fs::read_to_string(&p).unwrap();
                read += 1;
                for needle in ["unprotected", "run_pair_unprotected", "safety_off"] {
                    assert!(!text.contains(needle), "{} mentions {needle}", p.display());
                }
            }
        }
    }
    assert!(read >= 10, "{read} files read");
}
