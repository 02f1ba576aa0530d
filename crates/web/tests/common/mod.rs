//! The browser harness shared by the browser tests (browser.rs, video.rs): Debian's
//! headless Chromium driven by chromedriver over WebDriver (thirtyfour), and small helpers
//! to run scripts, wait for the page and take screenshots.

// Each test crate uses a different subset of these helpers.
#![allow(dead_code)]

use serde_json::{Value, json};
use std::net::TcpListener as StdListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use thirtyfour::prelude::*;

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

/// Kills chromedriver (which ends its browser) and removes the profile, however the
/// test ends.
pub struct Driver {
    child: Child,
    profile: PathBuf,
}

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.profile);
    }
}

pub fn free_port() -> u16 {
    StdListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port()
}

pub fn screenshots() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/screenshots");
    std::fs::create_dir_all(&dir).expect("screenshot dir");
    dir
}

pub async fn start_driver() -> (Driver, WebDriver) {
    for (path, package) in [(CHROMIUM, "chromium"), (CHROMEDRIVER, "chromium-driver")] {
        assert!(
            Path::new(path).exists(),
            "{path} is missing: install Debian's {package} (apt-get install -y chromium \
             chromium-driver; .ci/run does it). The browser tests cannot run without it."
        );
    }
    let port = free_port();
    let child = Command::new(CHROMEDRIVER)
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn chromedriver");
    let profile =
        std::env::temp_dir().join(format!("dynlab-chromium-{}-{}", std::process::id(), port));
    let guard = Driver { child, profile };
    // Wait for chromedriver to listen.
    let t0 = Instant::now();
    while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "chromedriver did not listen"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let mut caps = DesiredCapabilities::chrome();
    caps.set_binary(CHROMIUM).expect("binary");
    for arg in [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--window-size=1280,800",
        "--force-device-scale-factor=1",
        &format!("--user-data-dir={}", guard.profile.display()),
    ] {
        caps.add_arg(arg).expect("arg");
    }
    let driver = WebDriver::new(format!("http://127.0.0.1:{port}"), caps)
        .await
        .expect("a Chromium session");
    (guard, driver)
}

pub async fn js(driver: &WebDriver, script: &str, args: Vec<Value>) -> Value {
    driver
        .execute(script, args)
        .await
        .unwrap_or_else(|e| panic!("script failed: {e}\n{script}"))
        .json()
        .clone()
}

/// Waits until the JS expression is true.
pub async fn wait_for(driver: &WebDriver, expr: &str, what: &str) {
    let t0 = Instant::now();
    loop {
        if js(driver, &format!("return Boolean({expr});"), vec![]).await == json!(true) {
            return;
        }
        if t0.elapsed() > Duration::from_secs(15) {
            let state = js(
                driver,
                "return [document.body.dataset.state, document.getElementById('status') && document.getElementById('status').textContent, window.__errors];",
                vec![],
            )
            .await;
            panic!("timed out waiting for {what} ({expr}); page state {state}");
        }
        tokio::time::sleep(Duration::from_millis(40)).await;
    }
}

pub async fn full_screenshot(driver: &WebDriver, name: &str) {
    let h = js(
        driver,
        "return document.documentElement.scrollHeight;",
        vec![],
    )
    .await
    .as_u64()
    .unwrap_or(800)
    .clamp(800, 4000);
    driver
        .set_window_rect(0, 0, 1280, h as u32)
        .await
        .expect("resize");
    tokio::time::sleep(Duration::from_millis(150)).await;
    driver
        .screenshot(&screenshots().join(format!("{name}.png")))
        .await
        .expect("screenshot");
    driver
        .set_window_rect(0, 0, 1280, 800)
        .await
        .expect("resize");
}

pub async fn set_field(driver: &WebDriver, id: &str, text: &str) {
    // Set and announce the change the way typing and leaving the field does.
    js(
        driver,
        "const e = document.getElementById(arguments[0]); e.value = arguments[1];
         e.dispatchEvent(new Event('input', {bubbles: true}));
         e.dispatchEvent(new Event('change', {bubbles: true}));",
        vec![json!(id), json!(text)],
    )
    .await;
}

/// The text of the page's status line (`#status`).
pub async fn status_text(driver: &WebDriver) -> String {
    js(
        driver,
        "return document.getElementById('status').textContent;",
        vec![],
    )
    .await
    .as_str()
    .unwrap_or("")
    .to_string()
}

/// Asserts that the page logged no error (uncaught, console.error, CSP refusal).
pub async fn no_errors(driver: &WebDriver, page: &str) {
    let errors = js(
        driver,
        "return window.__errors || ['no error hook'];",
        vec![],
    )
    .await;
    assert_eq!(errors, json!([]), "console errors on {page}");
}

/// Narrows the window to a phone's (390 × 844) and asserts that nothing on the page is
/// wider than it.
pub async fn on_a_phone(driver: &WebDriver) {
    driver.set_window_rect(0, 0, 390, 844).await.expect("phone");
    tokio::time::sleep(std::time::Duration::from_millis(400)).await;
    let overflow = js(
        driver,
        "return document.documentElement.scrollWidth - window.innerWidth;",
        vec![],
    )
    .await;
    assert!(
        overflow.as_i64().unwrap_or(1) <= 0,
        "wider than a phone by {overflow} px"
    );
}

pub async fn runs(driver: &WebDriver) -> u64 {
    js(
        driver,
        "return Number(document.body.dataset.runs || 0);",
        vec![],
    )
    .await
    .as_u64()
    .unwrap_or(0)
}

/// Waits for a run newer than `before` to be shown.
pub async fn wait_run(driver: &WebDriver, before: u64) {
    wait_for(
        driver,
        &format!("Number(document.body.dataset.runs) > {before} && document.body.dataset.state === 'ready'"),
        "a new run",
    )
    .await;
}

/// Fraction of the canvas's pixels that are not near-white.
pub async fn inked(driver: &WebDriver, selector: &str) -> f64 {
    js(
        driver,
        "const c = document.querySelector(arguments[0]);
         const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
         let n = 0;
         for (let i = 0; i < d.length; i += 4) if (d[i] < 200 || d[i + 1] < 200 || d[i + 2] < 200) n++;
         return n / (c.width * c.height);",
        vec![json!(selector)],
    )
    .await
    .as_f64()
    .expect("fraction")
}

/// Starts the app on a free port of 127.0.0.1 and returns its base URL.
pub async fn serve() -> String {
    serve_app(dynlab_web::app()).await
}

/// Starts `app` (the lab, or the lab with the classroom) on a free port of 127.0.0.1 and
/// returns its base URL.
pub async fn serve_app(app: axum::Router) -> String {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let base = format!("http://{}", listener.local_addr().expect("addr"));
    tokio::spawn(dynlab_web::server::serve(listener, app));
    base
}

/// Clicks the element with this id, as the mouse does.
pub async fn click(driver: &WebDriver, id: &str) {
    driver
        .find(By::Id(id))
        .await
        .unwrap_or_else(|e| panic!("#{id}: {e}"))
        .click()
        .await
        .unwrap_or_else(|e| panic!("click #{id}: {e}"));
}
