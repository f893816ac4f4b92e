//! `semvis report` and `analyze --report`: the page's structure, parsed (the browser test of the
//! same page is scripts/test-report-browser.sh, run by `make test`).

use crate::analyze::{analyze, mixed_folder};
use crate::common::{s, semvis, stderr, tempdir};
use base64::Engine;

fn attr(tag: &tl::HTMLTag, name: &str) -> Option<String> {
    tag.attributes()
        .get(name)
        .flatten()
        .map(|v| v.as_utf8_str().into_owned())
}

#[test]
fn the_report_holds_every_image_failure_and_skip_and_nothing_external() {
    let tmp = tempdir();
    let (input, good) = mixed_folder(tmp.path());
    let out_dir = tmp.path().join("out");
    let out = analyze(&[&input], &out_dir, &["-r", "--figures", "--report"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("report.html"), "{}", stderr(&out));
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    let dom = tl::parse(&html, tl::ParserOptions::default()).unwrap();
    let p = dom.parser();
    let tags = |sel: &str| -> Vec<&tl::HTMLTag> {
        dom.query_selector(sel)
            .map(|it| it.filter_map(|h| h.get(p)?.as_tag()).collect())
            .unwrap_or_default()
    };
    // The features table, parsed on its own (tl selects by one simple selector).
    let table_html = dom
        .get_element_by_id("features")
        .and_then(|h| h.get(p))
        .map(|n| n.outer_html(p))
        .expect("a table with id features");
    let table = tl::parse(&table_html, tl::ParserOptions::default()).unwrap();
    let tp = table.parser();
    let in_table = |sel: &str| -> Vec<String> {
        table
            .query_selector(sel)
            .map(|it| {
                it.filter_map(|h| Some(h.get(tp)?.inner_text(tp).into_owned()))
                    .collect()
            })
            .unwrap_or_default()
    };
    // One row per analysed image (plus the header row), in file order, each linking to its
    // section.
    assert_eq!(in_table("tr").len(), good.len() + 1);
    let names = in_table("a");
    assert_eq!(names, good);
    let hrefs: Vec<String> = table
        .query_selector("a")
        .unwrap()
        .filter_map(|h| attr(h.get(tp)?.as_tag()?, "href"))
        .collect();
    for target in &hrefs {
        let id = target.strip_prefix('#').expect("an in-page link");
        assert!(dom.get_element_by_id(id).is_some(), "section {id}");
    }
    // The header: file and the feature columns, as in features.csv.
    let header = in_table("th");
    let csv = std::fs::read_to_string(out_dir.join("features.csv")).unwrap();
    assert_eq!(header.join(","), csv.lines().next().unwrap());
    // No external resource: every src and href is in the page, a data: URL, or a file beside it.
    for tag in tags("img")
        .iter()
        .chain(tags("a").iter())
        .chain(tags("script").iter())
    {
        for name in ["src", "href"] {
            if let Some(v) = attr(tag, name) {
                assert!(!v.contains("://"), "external {name}={v}");
                if let Some(b64) = v.strip_prefix("data:image/png;base64,") {
                    let png = base64::engine::general_purpose::STANDARD
                        .decode(b64)
                        .unwrap();
                    assert_eq!(&png[1..4], b"PNG");
                } else if !v.starts_with('#') {
                    assert!(out_dir.join(&v).is_file(), "{v} beside the report");
                }
            }
        }
    }
    // A thumbnail per image and its five figures.
    let imgs = tags("img");
    assert_eq!(imgs.len(), 6 * good.len());
    // The failed file with its stage, the skipped ones.
    let text = html.replace("&quot;", "\"");
    assert!(
        text.contains("<td>corrupt.tif</td><td>read</td>"),
        "corrupt.tif listed"
    );
    assert!(text.contains("<td>notes.txt</td><td>skipped</td>"));
    assert!(text.contains("<td>text_named.tif</td><td>skipped</td>"));
    // The summary counts.
    assert!(text.contains(&format!(
        "{} images analysed, 1 failed, 2 other files skipped",
        good.len()
    )));
    // The synthetic Zeiss-bar TIFF states 10 nm pixels: its thumbnail has a scale bar.
    assert!(
        text.contains("scale bar 100 nm"),
        "a 64-pixel-wide field of 10 nm: a 100 nm bar"
    );
    // Small enough to mail: thumbnails, not full-size images, inline.
    assert!(
        html.len() < 150 * 1024 * good.len().max(1),
        "{} bytes",
        html.len()
    );
}

#[test]
fn report_of_a_folder_with_predictions_and_errors() {
    let tmp = tempdir();
    let out = semvis().args(["report", s(tmp.path())]).output().unwrap();
    assert!(!out.status.success());
    assert!(stderr(&out).contains("no result files"), "{}", stderr(&out));
    // Predictions from a table: in_domain false rows are marked; measured values give the figure.
    let (input, _) = mixed_folder(tmp.path());
    let out_dir = tmp.path().join("out");
    let out = analyze(&[&input], &out_dir, &[]);
    assert_eq!(out.status.code(), Some(2));
    let pred = tmp.path().join("pred.csv");
    std::fs::write(
        &pred,
        "specimen,prediction,lower,upper,in_domain,outside\nS1,30.5,20,41,true,\nS2,35,25,45,false,x4 not in range\n",
    )
    .unwrap();
    let spec = tmp.path().join("spec.csv");
    std::fs::write(&spec, "specimen,y\nS1,31\nS2,33.5\nfbm,40\n").unwrap();
    let page = tmp.path().join("elsewhere/r.html");
    std::fs::create_dir_all(page.parent().unwrap()).unwrap();
    let out = semvis()
        .args([
            "report",
            s(&out_dir),
            "--out",
            s(&page),
            "--predictions",
            s(&pred),
        ])
        .args([
            "--specimens",
            s(&spec),
            "--measured",
            "y",
            "--title",
            "Batch <7>",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("<title>Batch &lt;7&gt;</title>"));
    assert!(
        html.contains("<tr class=\"bad\"><td data-v=\"S2\">S2</td>"),
        "S2 is outside the domain"
    );
    // The reference beside the measurement: one row per specimen of specimens.csv, the
    // reference and the difference in points, one point each on both figures.
    let mut table = csv::Reader::from_path(out_dir.join("specimens.csv")).unwrap();
    let measured: Vec<(String, f64)> = table
        .records()
        .map(|r| {
            let r = r.unwrap();
            (r[0].to_string(), 100.0 * r[2].parse::<f64>().unwrap())
        })
        .collect();
    assert_eq!(
        measured.len(),
        1,
        "the synthetic images are one specimen: {measured:?}"
    );
    let fmt = semvis::output::fmt_num;
    for (specimen, area) in &measured {
        let reference = 40.0;
        assert_eq!(specimen, "fbm");
        assert!(
            html.contains(&format!(
                "<title>y {reference}, measured area % {}</title>",
                fmt(*area)
            )),
            "{specimen}'s point"
        );
        let row = format!(
            "<td data-v=\"{r}\">{r}</td><td data-v=\"{d}\">{d}</td></tr>",
            r = fmt(reference),
            d = fmt(area - reference)
        );
        assert!(html.contains(&row), "{specimen}'s row ends {row}");
    }
    assert_eq!(
        html.matches("<circle").count(),
        1 + 2,
        "one measured, two predicted"
    );
    assert!(html.contains("<title>y 33.5, predicted 35</title>"));
    // A reference that is not a number is named with its row; --measured needs --specimens.
    std::fs::write(&spec, "specimen,y\nS1,31\nS2,n/a\n").unwrap();
    let out = semvis()
        .args(["report", s(&out_dir), "--out", s(&page)])
        .args(["--specimens", s(&spec), "--measured", "y"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("row 3: y is \"n/a\", not a number"),
        "{}",
        stderr(&out)
    );
    let out = semvis()
        .args(["report", s(&out_dir), "--measured", "y"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "a usage error");
    assert!(stderr(&out).contains("--specimens"), "{}", stderr(&out));
}

/// Every tag and attribute of a parsed page: (tag name, [(attribute, value)]).
fn all_tags(html: &str) -> Vec<(String, Vec<(String, String)>)> {
    let dom = tl::parse(html, tl::ParserOptions::default()).unwrap();
    let p = dom.parser();
    dom.nodes()
        .iter()
        .filter_map(|n| n.as_tag())
        .map(|t| {
            let attrs = t
                .attributes()
                .iter()
                .map(|(k, v)| {
                    (
                        k.into_owned(),
                        v.map(|v| v.into_owned()).unwrap_or_default(),
                    )
                })
                .collect();
            let _ = p;
            (t.name().as_utf8_str().into_owned(), attrs)
        })
        .collect()
}

#[test]
fn hostile_file_names_put_no_attribute_or_script_into_the_report() {
    let tmp = tempdir();
    let input = crate::browser::hostile_batch(tmp.path());
    let out_dir = tmp.path().join("out");
    let out = analyze(&[&input], &out_dir, &["--figures", "--report"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    let tags = all_tags(&html);
    // Only the page's own attributes: no event handler, one script (the page's), one style.
    for (tag, attrs) in &tags {
        for (k, _) in attrs {
            assert!(!k.to_ascii_lowercase().starts_with("on"), "<{tag} {k}=...>");
            if tag == "img" {
                assert!(["src", "alt"].contains(&k.as_str()), "<img {k}> injected");
            }
        }
    }
    let count = |name: &str| tags.iter().filter(|(t, _)| t == name).count();
    assert_eq!(count("script"), 1);
    assert_eq!(count("style"), 1);
    // Six images: a thumbnail and five figures each; each figure's src is percent-encoded and
    // names a file beside the page, decoded.
    assert_eq!(count("img"), 36);
    let mut figures = 0;
    for (_, attrs) in tags.iter().filter(|(t, _)| t == "img") {
        let src = &attrs.iter().find(|(k, _)| k == "src").expect("src").1;
        if src.starts_with("data:image/png;base64,") {
            continue;
        }
        figures += 1;
        assert!(
            !src.contains(['\'', '"', ' ', '#', '<']),
            "src {src} percent-encoded"
        );
        let bytes = percent_decode(src);
        use std::os::unix::ffi::OsStrExt;
        let file = out_dir.join(std::ffi::OsStr::from_bytes(&bytes));
        assert!(file.is_file(), "{src} -> {}", file.display());
    }
    assert_eq!(figures, 30);
    // The names are shown as text, escaped: the markup-like one is text, not a tag.
    assert!(html.contains("&lt;img src=x onerror=alert(2)&gt;.tif"));
    assert!(html.contains("a' onerror='alert(1)' x='.tif"));
    // The policy: the hashes of the page's own script and style, no 'unsafe-inline'.
    let csp = tags
        .iter()
        .find(|(t, a)| t == "meta" && a.iter().any(|(k, _)| k == "http-equiv"))
        .and_then(|(_, a)| a.iter().find(|(k, _)| k == "content"))
        .map(|(_, v)| v.clone())
        .expect("a Content-Security-Policy meta tag");
    assert_eq!(csp, semvis::report::content_security_policy());
    assert!(csp.contains("script-src 'sha256-") && !csp.contains("unsafe"));
}

/// `%XX` decoded to bytes (the inverse of the report's link encoding, written independently).
fn percent_decode(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            out.push(u8::from_str_radix(&s[i + 1..i + 3], 16).unwrap());
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    out
}
