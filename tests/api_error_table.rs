//! docs/api.md and openapi.yaml say what `src/error_code.rs` and `OutputFormat`
//! say: every error code with its status and title, every output format.

use dancegraph::error_code::ErrorCode;
use dancegraph::generate::OutputFormat;

fn read(path: &str) -> String {
    std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
}

fn spec() -> serde_json::Value {
    let yaml: serde_yaml::Value = serde_yaml::from_str(&read("openapi.yaml")).unwrap();
    serde_json::to_value(yaml).unwrap()
}

fn expected_table() -> String {
    let mut t = String::from("| code | HTTP | title |\n|---|---|---|\n");
    for c in ErrorCode::ALL {
        t.push_str(&format!("| `{c}` | {} | {} |\n", c.status(), c.title()));
    }
    t
}

#[test]
fn the_docs_table_is_the_error_table() {
    let docs = read("docs/api.md");
    let start = docs
        .find("| code | HTTP | title |")
        .expect("docs/api.md has the table");
    let end = docs[start..]
        .find("\n\n")
        .map_or(docs.len(), |i| start + i + 1);
    let expected = expected_table();
    assert_eq!(
        &docs[start..end],
        expected,
        "docs/api.md's error table differs from src/error_code.rs; it should read:\n{expected}"
    );
}

#[test]
fn openapi_lists_every_code_and_format() {
    let spec = spec();
    let enum_of = |schema: &str| -> Vec<String> {
        spec["components"]["schemas"][schema]["enum"]
            .as_array()
            .unwrap_or_else(|| panic!("no enum in schema {schema}"))
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    };
    let codes: Vec<String> = ErrorCode::ALL.iter().map(|c| c.to_string()).collect();
    assert_eq!(enum_of("ErrorCode"), codes);
    assert_eq!(
        spec["components"]["schemas"]["Problem"]["properties"]["code"]["$ref"],
        "#/components/schemas/ErrorCode"
    );
    let formats: Vec<String> = OutputFormat::all()
        .iter()
        .map(|f| f.name().to_string())
        .collect();
    assert_eq!(enum_of("Format"), formats);
}

/// Each format round-trips through its name and has what the result route needs.
#[test]
fn every_format_has_a_name_media_type_and_extension() {
    assert!(!OutputFormat::all().is_empty());
    for f in OutputFormat::all() {
        assert_eq!(OutputFormat::parse(f.name()), Some(*f));
        assert!(f.media_type().contains('/'), "{f:?}");
        assert!(!f.extension().is_empty(), "{f:?}");
        let json = serde_json::to_value(f).unwrap();
        assert_eq!(
            json,
            f.name(),
            "the options JSON spells it as ?format= does"
        );
    }
}
