//! `--xlsx FILE --formulas`: the integration as live spreadsheet formulas, evaluated by a
//! real spreadsheet engine (LibreOffice, headless; `.ci/run` installs it) and compared
//! with dynlab's own Euler and Heun numbers (`--csv` of the same run: the core's
//! integration of the built-in activity's native equations, or of the model file).
//!
//! LibreOffice is told to recalculate on load (a fresh profile with "Recalculation on
//! file load: always"). That it computes rather than shows the values stored with the
//! formulas is proved by editing a parameter's cell inside a written file (its stored
//! values are then those of the old value): LibreOffice's numbers are those of dynlab's
//! run with the new value. A second workbook written with another parameter has the very
//! same formulas and only another value in the parameter's named cell.

use calamine::{Data, Reader, Xlsx};
use std::path::{Path, PathBuf};
use std::process::Command;

fn dynlab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(args)
        .output()
        .expect("runs")
}

fn soffice() -> Option<&'static str> {
    ["soffice", "libreoffice"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok())
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dynlab-live-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A LibreOffice profile that recalculates every xlsx formula on load (its default for
/// files not saved by itself or Excel is to trust the stored values).
fn recalculating_profile(dir: &Path) -> PathBuf {
    let profile = dir.join("profile");
    let user = profile.join("user");
    std::fs::create_dir_all(&user).unwrap();
    std::fs::write(
        user.join("registrymodifications.xcu"),
        r#"<?xml version="1.0" encoding="UTF-8"?>
<oor:items xmlns:oor="http://openoffice.org/2001/registry" xmlns:xs="http://www.w3.org/2001/XMLSchema" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
<item oor:path="/org.openoffice.Office.Calc/Formula/Load"><prop oor:name="OOXMLRecalcMode" oor:op="fuse"><value>0</value></prop></item>
</oor:items>
"#,
    )
    .unwrap();
    profile
}

/// The sheet `sheet` of `xlsx` as LibreOffice computes it, as CSV text.
fn computed_sheet(soffice: &str, xlsx: &Path, sheet: &str) -> String {
    let dir = xlsx.parent().unwrap();
    let out = dir.join(format!(
        "{}-csv",
        xlsx.file_stem().unwrap().to_string_lossy()
    ));
    std::fs::create_dir_all(&out).unwrap();
    let o = Command::new(soffice)
        .arg(format!(
            "-env:UserInstallation=file://{}",
            recalculating_profile(dir).display()
        ))
        .args(["--headless", "--convert-to"])
        // CSV: comma, double quote, UTF-8, …, full precision (not as shown), every sheet.
        .arg("csv:Text - txt - csv (StarCalc):44,34,76,1,,0,false,true,false,false,false,-1")
        .arg("--outdir")
        .arg(&out)
        .arg(xlsx)
        .output()
        .expect("soffice runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stem = xlsx.file_stem().unwrap().to_string_lossy().into_owned();
    std::fs::read_to_string(out.join(format!("{stem}-{sheet}.csv")))
        .unwrap_or_else(|e| panic!("sheet {sheet} of {}: {e}", xlsx.display()))
}

/// The grid of the Integration sheet: column name (unit stripped) → values.
fn grid(csv: &str) -> Vec<(String, Vec<f64>)> {
    let mut lines = csv.lines().skip_while(|l| !l.starts_with("k,"));
    let header: Vec<String> = lines
        .next()
        .expect("a header row starting with k")
        .split(',')
        .map(|h| h.split(" [").next().unwrap_or(h).to_string())
        .collect();
    let mut cols: Vec<(String, Vec<f64>)> = header.into_iter().map(|h| (h, Vec::new())).collect();
    for line in lines {
        for (c, cell) in cols.iter_mut().zip(line.split(',')) {
            if !cell.is_empty() {
                c.1.push(
                    cell.parse()
                        .unwrap_or_else(|_| panic!("cell '{cell}' in {line}")),
                );
            }
        }
    }
    cols
}

/// dynlab's `--csv` table: column name (unit stripped) → values.
fn table(csv: &Path) -> Vec<(String, Vec<f64>)> {
    let text = std::fs::read_to_string(csv).unwrap();
    // Give the CSV the grid's step column so one parser reads both.
    let with_k: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            if i == 0 {
                format!("k,{l}\n")
            } else {
                format!("{},{l}\n", i - 1)
            }
        })
        .collect();
    grid(&with_k).into_iter().skip(1).collect()
}

/// Writes the workbook and the CSV of `args`, has LibreOffice compute the workbook, and
/// checks every column the two share, relative to each column's size. Returns the
/// number of values compared and the largest relative difference.
fn check(soffice: &str, dir: &Path, name: &str, args: &[&str]) -> (usize, f64) {
    let xlsx = dir.join(format!("{name}.xlsx"));
    let csv = dir.join(format!("{name}.csv"));
    let o = dynlab(
        &[
            args,
            &[
                "--xlsx",
                xlsx.to_str().unwrap(),
                "--formulas",
                "--csv",
                csv.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let sheet = grid(&computed_sheet(soffice, &xlsx, "Integration"));
    let want = table(&csv);
    let mut compared = 0;
    let mut worst: f64 = 0.0;
    for (col, values) in &want {
        let Some((_, got)) = sheet.iter().find(|(c, _)| c == col) else {
            continue;
        };
        assert_eq!(got.len(), values.len(), "{name}: column {col} rows");
        let scale = values
            .iter()
            .fold(0.0_f64, |s, v| s.max(v.abs()))
            .max(1e-300);
        for (i, (g, w)) in got.iter().zip(values).enumerate() {
            let rel = (g - w).abs() / scale;
            assert!(
                rel <= 1e-9,
                "{name}: {col} row {i}: spreadsheet {g} vs dynlab {w} (rel {rel:e})"
            );
            worst = worst.max(rel);
            compared += 1;
        }
    }
    assert!(compared >= 1000, "{name}: only {compared} values compared");
    eprintln!("{name}: {compared} values, largest difference {worst:e} of the column's size");
    (compared, worst)
}

/// The formulas of the Integration sheet and the Inputs sheet's values.
fn formulas_and_inputs(xlsx: &Path) -> (Vec<String>, Vec<(String, f64)>) {
    let mut book: Xlsx<_> = calamine::open_workbook(xlsx).unwrap();
    let f = book.worksheet_formula("Integration").unwrap();
    let formulas: Vec<String> = f.rows().flat_map(|r| r.iter().cloned()).collect();
    let inputs = book.worksheet_range("Inputs").unwrap();
    let values = inputs
        .rows()
        .skip(1)
        .filter_map(|r| match (&r[0], &r[1]) {
            (Data::String(n), Data::Float(v)) => Some((n.clone(), *v)),
            (Data::String(n), Data::Int(v)) => Some((n.clone(), *v as f64)),
            _ => None,
        })
        .collect();
    (formulas, values)
}

/// Copies `from` to `to` with the value of parameter `name` in the Inputs sheet
/// replaced by `value`: what a student typing in the cell does, done inside the file.
fn set_input(from: &Path, to: &Path, name: &str, value: f64) {
    use std::io::{Read, Write};
    let mut zin = zip::ZipArchive::new(std::fs::File::open(from).unwrap()).unwrap();
    let read = |zin: &mut zip::ZipArchive<std::fs::File>, entry: &str| {
        let mut text = String::new();
        zin.by_name(entry)
            .unwrap()
            .read_to_string(&mut text)
            .unwrap();
        text
    };
    // The sheets are sheet1.xml, sheet2.xml, … in the order workbook.xml lists them.
    let book = read(&mut zin, "xl/workbook.xml");
    let index = book
        .split("<sheet ")
        .skip(1)
        .position(|s| s.starts_with(r#"name="Inputs""#))
        .expect("an Inputs sheet");
    let sheet_path = format!("xl/worksheets/sheet{}.xml", index + 1);
    // The parameter's row: its position in the Inputs sheet, which calamine reads.
    let (_, inputs) = formulas_and_inputs(from);
    let row = 2 + inputs
        .iter()
        .position(|(n, _)| n == name)
        .expect("the parameter");
    let xml = read(&mut zin, &sheet_path);
    let cell = xml.find(&format!(r#"r="B{row}""#)).expect("the value cell");
    let v_start = cell + xml[cell..].find("<v>").unwrap() + 3;
    let v_end = v_start + xml[v_start..].find("</v>").unwrap();
    let edited = format!("{}{value:?}{}", &xml[..v_start], &xml[v_end..]);
    let mut zout = zip::ZipWriter::new(std::fs::File::create(to).unwrap());
    let options = zip::write::SimpleFileOptions::default();
    for i in 0..zin.len() {
        let mut entry = zin.by_index(i).unwrap();
        let entry_name = entry.name().unwrap().to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).unwrap();
        zout.start_file(&entry_name, options).unwrap();
        if entry_name == sheet_path {
            zout.write_all(edited.as_bytes()).unwrap();
        } else {
            zout.write_all(&bytes).unwrap();
        }
    }
    zout.finish().unwrap();
}

macro_rules! need_soffice {
    () => {
        match soffice() {
            Some(s) => s,
            None => {
                eprintln!("skipped: LibreOffice (soffice) is not installed; .ci/run installs libreoffice-calc-nogui");
                return;
            }
        }
    };
}

#[test]
fn elastic_pendulum_euler_and_heun_in_a_spreadsheet() {
    let s = need_soffice!();
    let dir = scratch("elastic");
    for method in ["euler", "heun"] {
        let args = [
            "run",
            "elastic-pendulum",
            "--method",
            method,
            "--dt",
            "1ms",
            "--set",
            "t_end=2s",
        ];
        check(s, &dir, &format!("elastic-{method}"), &args);
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn whirling_mass_euler_and_heun_in_a_spreadsheet() {
    let s = need_soffice!();
    let dir = scratch("whirling");
    for method in ["euler", "heun"] {
        let args = [
            "run",
            "whirling-mass",
            "--method",
            method,
            "--dt",
            "1ms",
            "--set",
            "t_end=3s",
        ];
        check(s, &dir, &format!("whirling-{method}"), &args);
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A model written as a user would, with the spreadsheet's traps: names that are cell
/// references (m1, R0) or reserved (R), -x^2, atan2's argument order, pi, sqrt, t.
const USER_MODEL: &str = r#"
[model]
id = "driven-pendulum"
t_end = "3 s"
[params]
m1 = "0.5 kg"
R  = "0.8 m"
g  = "9.81 m/s^2"
c  = "0.15"
A  = "2.5"
w  = "2.2 rad/s"
[state]
theta = "40 deg"
thetadot = "0 rad/s"
[equations]
"theta''" = "-g/R*sin(theta) - c*thetadot*sqrt(1 + thetadot^2) + A*cos(w*t) - -thetadot^2*0.01"
[outputs]
x = { expr = "R*sin(theta)", unit = "m" }
y = { expr = "-R*cos(theta)", unit = "m" }
angle = { expr = "atan2(x, -y)", unit = "rad" }
E = { expr = "m1*(R*thetadot)^2/2 - m1*g*R*cos(theta) + -thetadot^2*m1*R^2 + pi*0", unit = "J" }
"#;

#[test]
fn a_user_model_in_a_spreadsheet_and_a_parameter_change_reruns_it() {
    let s = need_soffice!();
    let dir = scratch("user");
    let file = dir.join("driven.toml");
    std::fs::write(&file, USER_MODEL).unwrap();
    let f = file.to_str().unwrap();
    for method in ["euler", "heun"] {
        check(
            s,
            &dir,
            &format!("user-{method}"),
            &["solve", f, "--method", method, "--dt", "1ms"],
        );
    }
    // The same sheet with R = 0.5 m: identical formulas, another value in the named
    // cell p_R, and LibreOffice's numbers are those of dynlab's run with R = 0.5 m.
    check(
        s,
        &dir,
        "user-R",
        &[
            "solve", f, "--method", "heun", "--dt", "1ms", "--set", "R=0.5m",
        ],
    );
    let (fa, ia) = formulas_and_inputs(&dir.join("user-heun.xlsx"));
    let (fb, ib) = formulas_and_inputs(&dir.join("user-R.xlsx"));
    assert!(
        fa.len() > 1000 && fa == fb,
        "the formulas differ between the two workbooks"
    );
    let differing: Vec<&str> = ia
        .iter()
        .zip(&ib)
        .filter(|(a, b)| a != b)
        .map(|(a, _)| a.0.as_str())
        .collect();
    assert_eq!(differing, ["R"], "only the parameter's cell differs");
    // The workbook of R = 0.8 m with its cell p_R changed to 0.5 inside the file (its
    // stored values still those of 0.8 m): LibreOffice recomputes the R = 0.5 m run.
    let edited = dir.join("user-edited.xlsx");
    set_input(&dir.join("user-heun.xlsx"), &edited, "R", 0.5);
    assert_eq!(formulas_and_inputs(&edited).1[1], ("R".to_string(), 0.5));
    let sheet = grid(&computed_sheet(s, &edited, "Integration"));
    let want = table(&dir.join("user-R.csv"));
    let before = table(&dir.join("user-heun.csv"));
    let column =
        |g: &[(String, Vec<f64>)], c: &str| g.iter().find(|(n, _)| n == c).unwrap().1.clone();
    let (got, want, before) = (
        column(&sheet, "theta"),
        column(&want, "theta"),
        column(&before, "theta"),
    );
    let last = want.len() - 1;
    assert!(
        (got[last] - want[last]).abs() <= 1e-9 * want[last].abs(),
        "{} vs {}",
        got[last],
        want[last]
    );
    assert!(
        (before[last] - want[last]).abs() > 1e-3,
        "the two runs should differ"
    );
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() <= 1e-9 * w.abs().max(1.0), "{g} vs {w}");
    }
    // The parameters are read by their prefixed names, and atan2(x, -y) is written
    // with the spreadsheet's argument order (columns: k, t, theta, thetadot, x, y, …;
    // the grid's first row is sheet row 6).
    assert!(fa.iter().any(|f| f.contains("p_R")) && !fa.iter().any(|f| f.contains("(R")));
    assert!(
        fa.iter()
            .any(|f| f.trim_start_matches('=') == "ATAN2(-F6,E6)"),
        "{:?}",
        fa.iter().find(|f| f.contains("ATAN2"))
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn formulas_need_a_spreadsheet_method_and_say_so() {
    let dir = scratch("refusals");
    let x = dir.join("a.xlsx");
    let x = x.to_str().unwrap();
    let o = dynlab(&["run", "elastic-pendulum", "--xlsx", x, "--formulas"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--formulas") && err.contains("euler"), "{err}");
    // --formulas without --xlsx is refused by the argument parser.
    let o = dynlab(&["run", "elastic-pendulum", "--formulas"]);
    assert_eq!(o.status.code(), Some(2));
    // A parameter the model file names differently is named in the error.
    let o = dynlab(&[
        "run",
        "spring-throw",
        "--method",
        "euler",
        "--set",
        "x1=0.2",
        "--xlsx",
        x,
        "--formulas",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("x1"));
    std::fs::remove_dir_all(&dir).ok();
}

/// Issue 19, item 7: a [lagrangian] model whose accelerations dynlab solves symbolically
/// (one or two coordinates) is written with those formulas, and the spreadsheet's
/// integration is dynlab's (which solves M q'' = f numerically at every step).
#[test]
fn a_lagrangian_model_in_a_spreadsheet() {
    let s = need_soffice!();
    let dir = scratch("lagrangian");
    let models = format!("{}/../../models", env!("CARGO_MANIFEST_DIR"));
    let file = format!("{models}/double-pendulum-lagrange.toml");
    for method in ["euler", "heun"] {
        let args = [
            "solve", &file, "--method", method, "--dt", "1ms", "--set", "t_end=2s",
        ];
        check(s, &dir, &format!("double-lagrange-{method}"), &args);
    }
    std::fs::remove_dir_all(&dir).ok();
}
