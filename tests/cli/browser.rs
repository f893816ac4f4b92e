//! The report in a real browser: headless Chromium driven over the DevTools protocol (its
//! `--remote-debugging-pipe`: JSON messages ending in NUL on file descriptors 3 and 4), with no
//! driver library. A batch of hostile file names is analysed, its report opened, and the page
//! must open no dialog, log no error (CSP violations included), load every image and land every
//! link on its section. A control page with an injected `onerror` handler shows that a dialog
//! would be caught.
//!
//! `#[ignore]`d in `cargo test` (it needs Chromium); `make test` runs it after
//! `scripts/test-report-browser.sh` has installed Chromium, with `SEMVIS_CHROMIUM` naming it.

use crate::common::{s, semvis, stderr, tempdir};
use serde_json::{json, Value};
use std::io::{Read, Write};
use std::os::fd::{AsRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// What the page did while it was open.
#[derive(Debug, Default)]
struct PageLog {
    dialogs: Vec<String>,
    errors: Vec<String>,
    failed_requests: Vec<String>,
    /// The value of the final check, evaluated in the page.
    check: Value,
}

struct Chromium {
    child: Child,
    to_browser: std::fs::File,
    from_browser: Receiver<Value>,
    next_id: u64,
    _profile: tempfile::TempDir,
}

fn chromium_path() -> PathBuf {
    let p = std::env::var_os("SEMVIS_CHROMIUM")
        .map(PathBuf::from)
        .or_else(|| {
            ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
                .iter()
                .map(PathBuf::from)
                .find(|p| p.is_file())
        })
        .expect(
            "SEMVIS_CHROMIUM or /usr/bin/chromium (scripts/test-report-browser.sh installs it)",
        );
    assert!(p.is_file(), "{}: no such browser", p.display());
    p
}

impl Chromium {
    fn start() -> Chromium {
        let profile = tempfile::tempdir().unwrap();
        // Pipes: the browser reads commands on fd 3 and writes replies and events on fd 4.
        let (cmd_read, cmd_write) = std::io::pipe().unwrap();
        let (evt_read, evt_write) = std::io::pipe().unwrap();
        let (cmd_read, evt_write): (OwnedFd, OwnedFd) = (cmd_read.into(), evt_write.into());
        let (r, w) = (cmd_read.as_raw_fd(), evt_write.as_raw_fd());
        let mut command = Command::new(chromium_path());
        command
            .args([
                "--headless=new",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--remote-debugging-pipe",
            ])
            .arg(format!("--user-data-dir={}", profile.path().display()))
            .arg("about:blank")
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        // SAFETY: between fork and exec only async-signal-safe calls (dup2) are made.
        unsafe {
            use std::os::unix::process::CommandExt;
            command.pre_exec(move || {
                // Out of the way first (the pipes may themselves be 3 or 4), then into place;
                // the copies have no close-on-exec flag.
                let (hr, hw) = (
                    libc::fcntl(r, libc::F_DUPFD, 10),
                    libc::fcntl(w, libc::F_DUPFD, 10),
                );
                if hr < 0 || hw < 0 || libc::dup2(hr, 3) < 0 || libc::dup2(hw, 4) < 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = command.spawn().expect("start chromium");
        drop(cmd_read);
        drop(evt_write);
        let (tx, rx) = channel();
        let mut evt_read = evt_read;
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            let mut chunk = [0u8; 1 << 16];
            while let Ok(n) = evt_read.read(&mut chunk) {
                if n == 0 {
                    break;
                }
                buf.extend_from_slice(&chunk[..n]);
                while let Some(end) = buf.iter().position(|&b| b == 0) {
                    let message: Vec<u8> = buf.drain(..=end).collect();
                    if let Ok(v) = serde_json::from_slice::<Value>(&message[..end]) {
                        if tx.send(v).is_err() {
                            return;
                        }
                    }
                }
            }
        });
        Chromium {
            child,
            to_browser: std::fs::File::from(OwnedFd::from(cmd_write)),
            from_browser: rx,
            next_id: 0,
            _profile: profile,
        }
    }

    /// Sends a command and waits for its reply; events that arrive meanwhile go to `log`.
    fn call(
        &mut self,
        session: Option<&str>,
        method: &str,
        params: Value,
        log: &mut PageLog,
    ) -> Value {
        self.next_id += 1;
        let id = self.next_id;
        let mut message = json!({"id": id, "method": method, "params": params});
        if let Some(s) = session {
            message["sessionId"] = json!(s);
        }
        let mut bytes = serde_json::to_vec(&message).unwrap();
        bytes.push(0);
        self.to_browser.write_all(&bytes).unwrap();
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let m = match self.from_browser.recv_timeout(left) {
                Ok(m) => m,
                Err(RecvTimeoutError::Timeout) => panic!("{method}: no reply in 60 s"),
                Err(RecvTimeoutError::Disconnected) => panic!("{method}: chromium went away"),
            };
            if m["id"] == json!(id) {
                assert!(m.get("error").is_none(), "{method}: {}", m["error"]);
                return m["result"].clone();
            }
            self.event(&m, log);
        }
    }

    /// Records an event; a dialog is also dismissed, so that the page goes on.
    fn event(&mut self, m: &Value, log: &mut PageLog) {
        let p = &m["params"];
        match m["method"].as_str().unwrap_or("") {
            "Page.javascriptDialogOpening" => {
                log.dialogs.push(format!("{} {}", p["type"], p["message"]));
                let session = m["sessionId"].as_str().map(str::to_string);
                self.next_id += 1;
                let mut reply = json!({"id": self.next_id, "method": "Page.handleJavaScriptDialog",
                    "params": {"accept": true}});
                if let Some(s) = session {
                    reply["sessionId"] = json!(s);
                }
                let mut bytes = serde_json::to_vec(&reply).unwrap();
                bytes.push(0);
                self.to_browser.write_all(&bytes).unwrap();
            }
            "Runtime.exceptionThrown" => log.errors.push(format!(
                "exception: {}",
                p["exceptionDetails"]["exception"]["description"]
            )),
            "Runtime.consoleAPICalled" if p["type"] == "error" || p["type"] == "warning" => log
                .errors
                .push(format!("console {}: {}", p["type"], p["args"])),
            "Log.entryAdded" if p["entry"]["level"] == "error" => {
                log.errors.push(format!("log: {}", p["entry"]["text"]))
            }
            "Network.loadingFailed" => log
                .failed_requests
                .push(format!("{} {}", p["errorText"], p["blockedReason"])),
            _ => {}
        }
    }

    /// Events for `wait`, into `log`.
    fn drain(&mut self, wait: Duration, log: &mut PageLog) {
        let deadline = Instant::now() + wait;
        while let Ok(m) = self
            .from_browser
            .recv_timeout(deadline.saturating_duration_since(Instant::now()))
        {
            self.event(&m, log);
        }
    }

    /// Opens `url` in a new tab, waits for its load event and a second more, then evaluates
    /// `check` (an expression giving a JSON string, awaited) in it.
    fn visit(&mut self, url: &str, check: &str) -> PageLog {
        let mut log = PageLog::default();
        let target = self.call(
            None,
            "Target.createTarget",
            json!({"url": "about:blank"}),
            &mut log,
        );
        let attached = self.call(
            None,
            "Target.attachToTarget",
            json!({"targetId": target["targetId"], "flatten": true}),
            &mut log,
        );
        let session = attached["sessionId"].as_str().unwrap().to_string();
        let s = Some(session.as_str());
        for domain in [
            "Page.enable",
            "Runtime.enable",
            "Log.enable",
            "Network.enable",
        ] {
            self.call(s, domain, json!({}), &mut log);
        }
        self.call(s, "Page.navigate", json!({"url": url}), &mut log);
        let deadline = Instant::now() + Duration::from_secs(60);
        loop {
            let m = self
                .from_browser
                .recv_timeout(deadline.saturating_duration_since(Instant::now()))
                .expect("the page loads within 60 s");
            let loaded = m["method"] == "Page.loadEventFired";
            self.event(&m, &mut log);
            if loaded {
                break;
            }
        }
        self.drain(Duration::from_secs(1), &mut log);
        let r = self.call(
            s,
            "Runtime.evaluate",
            json!({"expression": check, "awaitPromise": true, "returnByValue": true}),
            &mut log,
        );
        let text = r["result"]["value"].as_str().unwrap_or("null").to_string();
        log.check = serde_json::from_str(&text).unwrap_or(Value::Null);
        self.drain(Duration::from_millis(500), &mut log);
        log
    }
}

impl Drop for Chromium {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The check run in the page: images loaded, in-page links landing on their targets, and any
/// attribute named `on...` (an event handler) anywhere in the document.
const CHECK: &str = r##"(async () => {
  const imgs = Array.from(document.images);
  await Promise.all(imgs.map(i => i.complete ? null :
    new Promise(r => { i.addEventListener('load', r); i.addEventListener('error', r); })));
  const broken = imgs.filter(i => i.naturalWidth === 0).map(i => (i.getAttribute('src') || '').slice(0, 120));
  const links = Array.from(document.querySelectorAll('a[href^="#"]'));
  const missed = [];
  for (const a of links) {
    a.click();
    const t = document.getElementById(decodeURIComponent(location.hash.slice(1)));
    if (!t || location.hash !== a.getAttribute('href')) missed.push(a.getAttribute('href'));
  }
  const handlers = [];
  for (const el of document.querySelectorAll('*'))
    for (const at of el.attributes)
      if (at.name.toLowerCase().startsWith('on')) handlers.push(el.tagName + ' ' + at.name);
  return JSON.stringify({images: imgs.length, broken, links: links.length, missed, handlers,
    scripts: document.scripts.length});
})()"##;

fn file_url(p: &Path) -> String {
    let abs = std::fs::canonicalize(p).unwrap();
    format!("file://{}", semvis::report::url_path(abs.to_str().unwrap()))
}

/// Hostile names: quotes of both kinds, `#`, `%`, spaces, non-ASCII, bytes that are
/// not UTF-8, markup.
pub(crate) fn hostile_batch(dir: &Path) -> PathBuf {
    use std::os::unix::ffi::OsStrExt;
    let input = dir.join("in");
    std::fs::create_dir_all(&input).unwrap();
    let good = std::fs::read(crate::common::micrograph(
        "fbm_h030_256x192_8bit_zeissbar.tif",
    ))
    .unwrap();
    let names: [&[u8]; 6] = [
        b"it's #1.tif",
        b"a' onerror='alert(1)' x='.tif",
        b"50% \"best\".tif",
        "spaces and ünïcode.tif".as_bytes(),
        b"bad\xff\xfename.tif",
        b"<img src=x onerror=alert(2)>.tif",
    ];
    for n in names {
        std::fs::write(input.join(std::ffi::OsStr::from_bytes(n)), &good).unwrap();
    }
    input
}

#[test]
#[ignore = "needs Chromium: make test runs it (SEMVIS_CHROMIUM)"]
fn hostile_file_names_cannot_script_or_break_the_report_in_chromium() {
    let tmp = tempdir();
    let input = hostile_batch(tmp.path());
    let out = tmp.path().join("out");
    let run = semvis()
        .args([
            "analyze",
            s(&input),
            "--out",
            s(&out),
            "--figures",
            "--report",
            "-q",
        ])
        .output()
        .unwrap();
    assert_eq!(run.status.code(), Some(0), "{}", stderr(&run));
    let mut browser = Chromium::start();

    // The control: the same kind of injected handler, on a page without escaping or CSP, is
    // seen as a dialog, so the checks below can fail.
    let control = tmp.path().join("control.html");
    std::fs::write(&control, "<img src='missing.png' onerror='alert(1)'>").unwrap();
    let log = browser.visit(&file_url(&control), CHECK);
    assert_eq!(log.dialogs.len(), 1, "the control page's alert: {log:?}");
    assert_eq!(log.check["handlers"].as_array().unwrap().len(), 1);

    // And a script the page's policy does not allow is logged as an error.
    let blocked = tmp.path().join("blocked.html");
    std::fs::write(
        &blocked,
        "<meta http-equiv='Content-Security-Policy' content=\"script-src 'none'\">\
         <script>document.title='ran'</script>",
    )
    .unwrap();
    let log = browser.visit(&file_url(&blocked), CHECK);
    assert!(
        log.errors
            .iter()
            .any(|e| e.contains("Content Security Policy")),
        "the control page's blocked script: {log:?}"
    );

    let log = browser.visit(&file_url(&out.join("report.html")), CHECK);
    assert!(log.dialogs.is_empty(), "dialogs: {:?}", log.dialogs);
    assert!(log.errors.is_empty(), "errors: {:?}", log.errors);
    assert!(
        log.failed_requests.is_empty(),
        "failed: {:?}",
        log.failed_requests
    );
    let c = &log.check;
    // Six images, each a thumbnail and five figures.
    assert_eq!(c["images"], json!(36), "{c}");
    assert_eq!(c["broken"], json!([]), "{c}");
    assert_eq!(c["links"], json!(6), "{c}");
    assert_eq!(c["missed"], json!([]), "{c}");
    assert_eq!(c["handlers"], json!([]), "{c}");
    assert_eq!(c["scripts"], json!(1), "{c}");
}
