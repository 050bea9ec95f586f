//! What a newcomer meets first: help texts that document every argument
//! with true defaults, `check` on any file sinter reads, `--set` that creates
//! missing blocks and warns when it drops fields, and a README that says how
//! to install.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use clap::CommandFactory;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_sinter")
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn sinter(args: &[&dyn AsRef<std::ffi::OsStr>]) -> Output {
    let mut c = Command::new(exe());
    for a in args {
        c.arg(a);
    }
    c.current_dir(std::env::temp_dir())
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn out(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn every_argument_of_every_subcommand_has_a_description() {
    let cli = sinter::cli::Cli::command();
    let mut missing = Vec::new();
    for sub in cli.get_subcommands() {
        if sub.get_about().is_none() {
            missing.push(format!("`{}` itself", sub.get_name()));
        }
        for arg in sub.get_arguments() {
            let id = arg.get_id().as_str();
            if matches!(id, "help" | "version") || arg.is_hide_set() {
                continue;
            }
            if arg.get_help().is_none() && arg.get_long_help().is_none() {
                missing.push(format!("{} {id}", sub.get_name()));
            }
        }
    }
    assert!(missing.is_empty(), "undocumented: {missing:?}");
}

#[test]
fn run_help_states_the_real_default_output_directory() {
    let o = sinter(&[&"run", &"--help"]);
    let h = out(&o);
    assert!(
        h.contains("runs/<scene file name without .ron>") && h.contains("runs/impact78"),
        "{h}"
    );
    // And it is the one used: `run` with no --out writes there.
    let d = std::env::temp_dir().join(format!("sinter-cli-default-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let o = Command::new(exe())
        .args(["run", "--quiet"])
        .arg(root().join("scenes/two_beads.ron"))
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", out(&o));
    assert!(d.join("runs/two_beads/summary.json").is_file());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn check_recognises_sweeps_recipes_and_body_files() {
    let o = sinter(&[&"check", &root().join("scenes/sweep_example.ron")]);
    let t = out(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("runs: 1008"), "{t}");
    assert!(t.contains("sweep.csv") && t.contains("index"), "{t}");
    assert!(!t.contains("Expected struct"), "{t}");

    let o = sinter(&[&"check", &root().join("scenes/target/recipe.ron")]);
    let t = out(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("stages (6)") && t.contains("target.body.ron"),
        "{t}"
    );

    let o = sinter(&[&"check", &root().join("scenes/target/target.body.ron")]);
    let t = out(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("particles: 90"), "{t}");

    // A broken sweep is still a located error, exit 2.
    let d = std::env::temp_dir().join(format!("sinter-cli-check-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::copy(root().join("scenes/two_beads.ron"), d.join("base.ron")).unwrap();
    let bad = d.join("bad_sweep.ron");
    std::fs::write(
        &bad,
        "Sweep(\n    base: \"base.ron\",\n    params: Param(path: \"materials.glass.density\", values: [2500.0, -1.0]),\n)\n",
    )
    .unwrap();
    let o = sinter(&[&"check", &bad]);
    let t = out(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("bad_sweep.ron:3:") && t.contains("must be > 0"),
        "{t}"
    );
    // And a bad body file.
    let body = d.join("bad.body.ron");
    std::fs::write(
        &body,
        "Body(\n    particles: [(id: 0, position: (0.0, 0.0, 0.0), radius: -1.0)],\n)\n",
    )
    .unwrap();
    let o = sinter(&[&"check", &body]);
    let t = out(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("bad.body.ron:2:") && t.contains("radius"), "{t}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn set_creates_missing_blocks_and_warns_when_it_drops_fields() {
    let two = root().join("scenes/two_beads.ron");
    assert!(
        !std::fs::read_to_string(&two).unwrap().contains("output:"),
        "the test needs a scene without an output block"
    );
    let o = sinter(&[
        &"check",
        &two,
        &"--set",
        &"output.vtk=true",
        &"--set",
        &"run.output_interval=Steps(10)",
        &"--set",
        &"neighbour.skin=0.5",
    ]);
    assert!(o.status.success(), "{}", out(&o));
    // A field of an optional block that is not a struct is still an error that says why.
    let o = sinter(&[&"check", &two, &"--set", &"run.stop_when.quiet=1"]);
    assert_eq!(o.status.code(), Some(2), "{}", out(&o));
    // Replacing a whole block: the dropped fields are named.
    let o = sinter(&[
        &"check",
        &root().join("scenes/impact78.ron"),
        &"--set",
        &"output=(vtk: true)",
        &"--set",
        &"run.output_interval=Time(1e-3)",
    ]);
    let t = out(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains(
            "warning: `--set output=(vtk: true)` replaces all of `output`, dropping `experiment`"
        ),
        "{t}"
    );
    assert!(t.contains("--set output.vtk=…"), "{t}");
}

#[test]
fn set_created_blocks_are_used() {
    // The created block is real: a body file appears where it says.
    let d = std::env::temp_dir().join(format!("sinter-cli-set-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    let o = sinter(&[
        &"run",
        &"--quiet",
        &root().join("scenes/two_beads.ron"),
        &"--out",
        &d,
        &"--set",
        &"output.body_file=\"pair.body.ron\"",
    ]);
    assert!(o.status.success(), "{}", out(&o));
    assert!(d.join("pair.body.ron").is_file());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_readme_says_how_to_install_and_that_the_first_build_is_slow() {
    let r = std::fs::read_to_string(root().join("README.md")).unwrap();
    let first_screen: String = r.lines().take(40).collect::<Vec<_>>().join("\n");
    assert!(
        first_screen.contains("cargo install --path ."),
        "no install command"
    );
    assert!(
        first_screen.contains("first build"),
        "the first screen does not say the first build takes minutes"
    );
    // The first screen keeps its two commands.
    assert!(first_screen.contains("cargo run --release -- run scenes/impact78.ron"));
    assert!(first_screen.contains("cargo test --release"));
}
