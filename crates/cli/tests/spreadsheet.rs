//! The workbook `dynlab run --xlsx` writes, opened by a real spreadsheet engine
//! (LibreOffice, headless, installed by `.ci/run`): every sheet converts, and the numbers
//! it reads are the ones `dynlab run --json` and `--csv` print.

use std::path::Path;
use std::process::Command;

fn dynlab(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(args)
        .output()
        .expect("runs")
}

/// Every sheet of `xlsx` as CSV text, by LibreOffice.
fn sheets_by_libreoffice(xlsx: &Path, out: &Path) -> Vec<(String, String)> {
    let soffice = ["soffice", "libreoffice"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok())
        .expect("LibreOffice (soffice) is needed for this test; .ci/run installs libreoffice-calc-nogui");
    let profile = out.join("profile");
    let status = Command::new(soffice)
        .arg(format!(
            "-env:UserInstallation=file://{}",
            profile.display()
        ))
        .args(["--headless", "--convert-to"])
        // CSV filter options: comma, double quote, UTF-8, from line 1, …, -1 = every sheet.
        .arg("csv:Text - txt - csv (StarCalc):44,34,76,1,,0,false,true,false,false,false,-1")
        .arg("--outdir")
        .arg(out)
        .arg(xlsx)
        .output()
        .expect("soffice runs");
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let stem = xlsx.file_stem().unwrap().to_string_lossy().into_owned();
    let mut sheets: Vec<(String, String)> = std::fs::read_dir(out)
        .unwrap()
        .filter_map(|e| {
            let name = e.ok()?.file_name().to_string_lossy().into_owned();
            let sheet = name
                .strip_prefix(&format!("{stem}-"))?
                .strip_suffix(".csv")?
                .to_string();
            Some((sheet, std::fs::read_to_string(out.join(&name)).ok()?))
        })
        .collect();
    sheets.sort();
    sheets
}

#[test]
fn libreoffice_reads_the_numbers_dynlab_computed() {
    let dir = std::env::temp_dir().join(format!("dynlab-lo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let xlsx = dir.join("throw.xlsx");
    let csv = dir.join("throw.csv");
    let args = ["run", "spring-throw", "--samples", "40"];
    let o = dynlab(
        &[
            &args[..],
            &[
                "--xlsx",
                xlsx.to_str().unwrap(),
                "--csv",
                csv.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value =
        serde_json::from_slice(&dynlab(&[&args[..], &["--json"]].concat()).stdout).unwrap();

    let sheets = sheets_by_libreoffice(&xlsx, &dir);
    let names: Vec<&str> = sheets.iter().map(|(n, _)| n.as_str()).collect();
    for want in ["Results", "Parameters", "Table"] {
        assert!(names.contains(&want), "sheets {names:?}");
    }
    let sheet = |n: &str| &sheets.iter().find(|(s, _)| s == n).unwrap().1;

    // Results: key, value, unit, meaning; LibreOffice prints 15 significant digits.
    let mut checked = 0;
    for line in sheet("Results").lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        let Some(want) = json["results"][cells[0]].as_f64() else {
            continue;
        };
        let got: f64 = cells[1].parse().unwrap();
        assert!(
            (got - want).abs() <= 1e-14 * want.abs().max(1.0),
            "{}: {got} vs {want}",
            cells[0]
        );
        checked += 1;
    }
    assert!(checked >= 8, "{checked} results checked");

    // The time series: the same rows as the CSV, header with units.
    let table = sheet("Table");
    let from_csv = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(table.lines().next(), from_csv.lines().next());
    assert_eq!(table.lines().count(), from_csv.lines().count());
    for (a, b) in table.lines().zip(from_csv.lines()).skip(1) {
        for (x, y) in a.split(',').zip(b.split(',')) {
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((x - y).abs() <= 1e-14 * y.abs().max(1.0), "{x} vs {y}");
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
