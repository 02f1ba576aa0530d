//! The table reader on files as spreadsheets in other locales save them, and on files
//! that would be read wrongly (issue 18, item 4).

use dynlab_activities::units::Dimension;
use dynlab_analysis::measure::{pendulum, trials_from};
use dynlab_analysis::table::{MAX_ROWS, Table};

/// The repository's pendulum trials as Excel saves them in a German or French locale:
/// `;` between the columns and decimal commas.
const COMMAS: &str = "# trials\nL [ft],sigma_L [in],N,total [s],sigma_total [s],theta0 [deg]\n\
    15,0.5,10,42.99,0.1,10\n16,0.5,10,44.51,0.1,10\n17,0.5,10,45.66,0.1,10\n";

fn semicolons(text: &str) -> String {
    text.replace(',', ";").replace('.', ",")
}

#[test]
fn a_semicolon_file_with_decimal_commas_reads_as_the_comma_file() {
    let excel = semicolons(COMMAS);
    assert!(excel.contains("42,99;0,1"), "{excel}");
    let a = Table::parse(&excel).unwrap();
    let b = Table::parse(COMMAS).unwrap();
    assert_eq!(a, b);
    for (name, dim) in [("L", Dimension::LENGTH), ("total", Dimension::TIME)] {
        assert_eq!(
            a.quantity(name, dim).unwrap(),
            b.quantity(name, dim).unwrap()
        );
    }
    let (ga, gb) = (
        pendulum(&trials_from(&a).unwrap()).unwrap(),
        pendulum(&trials_from(&b).unwrap()).unwrap(),
    );
    assert_eq!(ga, gb);
}

#[test]
fn tabs_and_points_in_a_semicolon_file_are_read_too() {
    let tabs = Table::parse("L [m]\tT [s]\n2.5\t3.17\n").unwrap();
    let points = Table::parse("L [m];T [s]\n2.5;3.17\n").unwrap();
    let plain = Table::parse("L [m],T [s]\n2.5,3.17\n").unwrap();
    assert_eq!(tabs, plain);
    assert_eq!(points, plain);
    // A text cell keeps its comma; a quoted header may hold a semicolon.
    let t = Table::parse("ball;h_drop [m]\nred, small;1,5\n").unwrap();
    assert_eq!(t.column("ball").unwrap().cells, ["red, small"]);
    assert_eq!(t.column("h_drop").unwrap().cells, ["1.5"]);
    let t = Table::parse("\"a;b\",T [s]\n1,2\n").unwrap();
    assert_eq!(t.columns.len(), 2);
}

#[test]
fn a_decimal_comma_in_a_comma_file_says_how_to_write_it() {
    let t = Table::parse("L [m]\tT [s]\n2,5\t3\n").unwrap();
    let e = t.quantity("L", Dimension::LENGTH).unwrap_err();
    assert!(e.message.contains("'2,5' is not a number"), "{e}");
    assert!(e.message.contains("';'"), "{e}");
}

#[test]
fn excels_utf8_byte_order_mark_is_skipped() {
    let t = Table::parse("\u{feff}L [m],T [s]\n2,3\n").unwrap();
    assert_eq!(t.columns[0].name, "L");
}

#[test]
fn two_columns_of_one_name_are_refused_naming_it() {
    for text in [
        "L [m],T [s],L [ft]\n1,2,3\n",
        "L [m];T [s];l\n1;2;3\n",
        "L,T,L\n1,2,3\n",
    ] {
        let e = Table::parse(text).unwrap_err();
        assert_eq!(e.field, "csv", "{text}");
        assert!(
            e.message.contains("the column 'L' twice")
                || e.message.contains("the column 'l' twice"),
            "{text}: {e}"
        );
        assert!(e.message.contains("columns 1 and 3"), "{text}: {e}");
    }
    // Empty names (a trailing separator) are not duplicates of each other.
    assert!(Table::parse("L [m],T [s],,\n1,2,,\n").is_ok());
}

#[test]
fn more_rows_than_are_read_are_refused() {
    let mut text = String::from("t [s],x [m]\n");
    for i in 0..=MAX_ROWS {
        text += &format!("{i},1\n");
    }
    let e = Table::parse(&text).unwrap_err();
    assert!(
        e.message.contains(&format!("more than {MAX_ROWS} rows")),
        "{e}"
    );
    let at_limit: String = text
        .lines()
        .take(MAX_ROWS + 1)
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(Table::parse(&at_limit).unwrap().rows(), MAX_ROWS);
}
