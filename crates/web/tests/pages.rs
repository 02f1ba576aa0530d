//! The pages through the router: each is rendered from a template extending base.html,
//! so each has one head, one header and the same footer; the model and worksheet pages
//! are the activity page with their parts in it; and `dynlab_web::pages` renders another
//! crate's page in the same frame.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use dynlab_web::pages;
use http_body_util::BodyExt;
use serde_json::Value;
use tower::ServiceExt;

/// Status, content type, cache control and body of `GET uri`.
async fn get(uri: &str) -> (StatusCode, String, String, String) {
    let response = dynlab_web::app()
        .oneshot(Request::get(uri).body(Body::empty()).expect("request"))
        .await
        .expect("infallible service");
    let status = response.status();
    let header = |name| {
        response
            .headers()
            .get(name)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string()
    };
    let (ty, cache) = (header(header::CONTENT_TYPE), header(header::CACHE_CONTROL));
    let bytes = response
        .into_body()
        .collect()
        .await
        .expect("body")
        .to_bytes();
    let body = String::from_utf8(bytes.to_vec()).expect("utf-8");
    (status, ty, cache, body)
}

/// The footer element of a page, whole.
fn footer(html: &str) -> &str {
    let start = html.find("<footer class=\"foot\">").expect("a footer");
    let end = start + html[start..].find("</footer>").expect("a closed footer");
    &html[start..end]
}

const PAGES: [(&str, u16); 8] = [
    ("/", 200),
    ("/activities/pendulum-g", 200),
    ("/activities/pendulum-g/worksheet", 200),
    ("/models", 200),
    ("/video", 200),
    ("/analysis", 200),
    ("/activities/no-such-activity", 404),
    ("/no/such/page", 404),
];

#[tokio::test]
async fn every_page_has_one_head_one_header_and_the_same_footer() {
    let (_, _, _, index) = get("/").await;
    let foot = footer(&index).to_string();
    for link in [
        "href=\"/assets/vendor/uplot-1.6.32/LICENSE\"",
        "href=\"/api/activities\"",
        "href=\"/video\"",
        "href=\"/analysis\"",
    ] {
        assert!(foot.contains(link), "the footer lacks {link}: {foot}");
    }
    for (uri, status) in PAGES {
        let (s, ty, cache, html) = get(uri).await;
        assert_eq!(s.as_u16(), status, "{uri}");
        assert_eq!(ty, "text/html; charset=utf-8", "{uri}");
        assert_eq!(cache, "no-cache", "{uri}");
        assert!(html.starts_with("<!doctype html>\n"), "{uri}");
        assert!(html.ends_with("</html>\n"), "{uri}");
        for (part, count) in [
            ("<head>", 1),
            ("<header class=\"top\">", 1),
            ("<a class=\"brand\" href=\"/\">dynlab</a>", 1),
            ("<footer", 1),
            ("<main", 1),
            ("<link rel=\"stylesheet\" href=\"/assets/app.css\">", 1),
            ("<script src=\"/assets/common.js\" defer></script>", 1),
            ("<link rel=\"icon\" href=\"/assets/favicon.svg\"", 1),
            // Nothing of the templates is left over.
            ("{%", 0),
            ("{{", 0),
            ("{#", 0),
        ] {
            assert_eq!(html.matches(part).count(), count, "{uri}: {part}");
        }
        assert_eq!(footer(&html), foot, "{uri}");
    }
}

#[tokio::test]
async fn each_page_keeps_the_ids_classes_and_script_order_its_scripts_read() {
    let scripts = |html: &str| -> Vec<String> {
        html.split("<script src=\"")
            .skip(1)
            .map(|s| s.split('"').next().unwrap_or("").to_string())
            .collect()
    };
    let activity = [
        "/assets/common.js",
        "/assets/vendor/uplot-1.6.32/uPlot.iife.min.js",
        "/assets/scene.js",
        "/assets/charts.js",
    ];
    let with = |extra: &[&str]| -> Vec<String> {
        activity
            .iter()
            .chain(extra)
            .chain(&["/assets/activity.js"])
            .map(|s| s.to_string())
            .collect()
    };
    let cases: [(&str, Vec<String>, &[&str]); 6] = [
        (
            "/",
            vec![
                "/assets/common.js".into(),
                "/assets/scene.js".into(),
                "/assets/index.js".into(),
            ],
            &[
                "<body data-state=\"loading\">",
                "<main id=\"main\" class=\"index\">",
                "<span class=\"tagline\">",
                "id=\"cards\"",
                "id=\"video-link\"",
            ],
        ),
        (
            "/activities/pendulum-g",
            with(&[]),
            &[
                "<body data-state=\"loading\" data-runs=\"0\">",
                "<main id=\"main\" class=\"activity\">",
                "<nav aria-label=\"breadcrumb\"><a href=\"/\">Activities</a> › <span id=\"crumb-title\">…</span></nav>",
                "<details open><summary>The problem</summary><p id=\"statement\"",
                "<div class=\"card\">\n      <h2>Results</h2>",
                "id=\"charts\"",
            ],
        ),
        (
            "/models",
            with(&["/assets/model.js"]),
            &[
                "<body data-state=\"loading\" data-runs=\"0\">",
                "<main id=\"main\" class=\"activity model-page\">",
                "<a href=\"/\">Activities</a> › <a href=\"/models\">Your model</a> › <span id=\"crumb-title\">…</span>",
                "<p id=\"summary\" class=\"lead\"></p>\n    <section class=\"card editor\"",
                "<details><summary>The problem statement</summary><p id=\"statement\"",
                "id=\"model-text\"",
                "id=\"check-run\"",
            ],
        ),
        (
            "/activities/pendulum-g/worksheet",
            with(&["/assets/worksheet.js"]),
            &[
                "<body data-state=\"loading\" data-runs=\"0\">",
                "<main id=\"main\" class=\"activity worksheet-page\">",
                "<a id=\"crumb-activity\" href=\"/\"><span id=\"crumb-title\">…</span></a> › worksheet</nav>",
                "<p class=\"note\" id=\"results-hidden\">",
                "<div class=\"card\" id=\"results-card\" hidden>",
                "</section>\n  <aside id=\"worksheet\" class=\"sheet\"",
                "</aside>\n</main>",
                "id=\"questions\"",
            ],
        ),
        (
            "/video",
            vec![
                "/assets/common.js".into(),
                "/assets/vendor/uplot-1.6.32/uPlot.iife.min.js".into(),
                "/assets/charts.js".into(),
                "/assets/tracker.js".into(),
                "/assets/video.js".into(),
            ],
            &[
                "<body data-state=\"empty\" data-frame=\"-1\">",
                "<main id=\"main\" class=\"activity video\">",
                "id=\"frame\"",
            ],
        ),
        (
            "/analysis",
            vec![
                "/assets/common.js".into(),
                "/assets/vendor/uplot-1.6.32/uPlot.iife.min.js".into(),
                "/assets/charts.js".into(),
                "/assets/analysis.js".into(),
            ],
            &[
                "<body data-state=\"loading\">",
                "<main id=\"main\" class=\"activity analysis\">",
                "id=\"in-csv\"",
            ],
        ),
    ];
    for (uri, want, parts) in cases {
        let (status, _, _, html) = get(uri).await;
        assert_eq!(status, StatusCode::OK, "{uri}");
        assert_eq!(scripts(&html), want, "{uri}");
        for part in parts {
            assert!(html.contains(part), "{uri} lacks {part}");
        }
        // A library's stylesheet comes before app.css, which adjusts it.
        if let Some(lib) = html.find("uPlot.min.css") {
            assert!(lib < html.find("/assets/app.css").unwrap_or(0), "{uri}");
        }
    }
    // An activity's worksheet page exists only for an activity with a worksheet.
    let (status, _, _, html) = get("/activities/no-such-activity/worksheet").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert!(html.contains("<h1>Not found</h1>"));
    // The templates are not assets.
    let (status, _, _, _) = get("/assets/activity.html").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
}

#[test]
fn every_embedded_template_renders_and_another_crate_can_extend_base() {
    let names = pages::template_names();
    for name in [
        "base.html",
        "index.html",
        "activity.html",
        "model.html",
        "worksheet.html",
        "video.html",
        "analysis.html",
        "404.html",
    ] {
        assert!(names.iter().any(|n| n == name), "{name}: {names:?}");
    }
    let env = pages::environment();
    for name in &names {
        let response = pages::render(&env, name, StatusCode::OK, ());
        assert_eq!(response.status(), StatusCode::OK, "{name}");
    }
    assert!(pages::template_source("no-such.html").is_none());
    // Another crate's templates come first, and extend ours.
    let env = pages::environment_with(|name| {
        match name {
        "class.html" => Some(
            "{% extends \"base.html\" %}\n\
             {% block title %}Class {{ code }} — dynlab{% endblock %}\n\
             {% block main %}<main id=\"main\" class=\"class\"><h1>{{ code }}</h1></main>{% endblock %}\n\
             {% block foot_extra %} · <a href=\"/class\">class</a>{% endblock %}\n"
                .to_string(),
        ),
        _ => None,
    }
    });
    let page = env
        .get_template("class.html")
        .and_then(|t| t.render(pages::minijinja::context! { code => "<P2>" }))
        .expect("renders");
    assert!(
        page.contains("<title>Class &lt;P2&gt; — dynlab</title>"),
        "{page}"
    );
    assert!(page.contains("<main id=\"main\" class=\"class\"><h1>&lt;P2&gt;</h1></main>"));
    assert!(page.contains("/api/activities</a> · <a href=\"/class\">class</a></footer>"));
    assert_eq!(page.matches("<head>").count(), 1);
}

#[tokio::test]
async fn a_template_that_does_not_render_is_a_500_refusal_not_a_panic() {
    let env = pages::environment_with(|name| {
        (name == "broken.html").then(|| {
            "{% extends \"base.html\" %}{% block main %}{{ missing }}{% endblock %}".to_string()
        })
    });
    for name in ["broken.html", "no-such.html"] {
        let response = pages::render(&env, name, StatusCode::OK, ());
        assert_eq!(
            response.status(),
            StatusCode::INTERNAL_SERVER_ERROR,
            "{name}"
        );
        let bytes = response
            .into_body()
            .collect()
            .await
            .expect("body")
            .to_bytes();
        let v: Value = serde_json::from_slice(&bytes).expect("JSON");
        let error = v["error"].as_str().expect("a message");
        assert!(error.contains(name), "{error}");
        assert!(error.contains("a defect, please report it"), "{error}");
        assert_eq!(v["field"], Value::Null);
    }
    // html() alone: the headers of a page.
    let response = pages::html(StatusCode::NOT_FOUND, "<!doctype html>".into());
    assert_eq!(response.status(), StatusCode::NOT_FOUND);
    assert_eq!(
        response.headers()[header::CONTENT_TYPE],
        "text/html; charset=utf-8"
    );
    assert_eq!(response.headers()[header::CACHE_CONTROL], "no-cache");
}
