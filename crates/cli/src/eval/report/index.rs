//! `index.html`: the summary table (every figure of `summary.json`), links to the replay, the
//! JSON, each drawn episode's figures (PNG shown, SVG linked) and CSV, and the per-episode table.

use std::fmt::Write;

use serde_json::Value;

use super::replay::html_escape;

/// One drawn episode's section.
pub struct Section<'a> {
    /// Sub-directory (`best`, `median`).
    pub dir: &'a str,
    /// Heading, e.g. `best: episode 3 (first lap 5.85 s)`.
    pub heading: String,
    /// Figure file stems in `dir` with their captions.
    pub figures: Vec<(&'static str, &'static str)>,
}

/// A value as table text: numbers to 4 significant decimals, arrays joined, `null` as `-`.
fn cell(v: &Value) -> String {
    match v {
        Value::Null => "-".into(),
        Value::Number(x) if x.is_f64() => {
            let f = x.as_f64().unwrap_or(f64::NAN);
            if f.abs() >= 100.0 {
                format!("{f:.1}")
            } else {
                format!("{f:.3}")
            }
        }
        Value::Array(a) => a.iter().map(cell).collect::<Vec<_>>().join(" "),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// `(dotted key, value)` of every scalar of `v` but `per_episode`, depth first.
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if prefix.is_empty() && k == "per_episode" {
                    continue;
                }
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, x, out);
            }
        }
        _ => out.push((prefix.to_string(), cell(v))),
    }
}

/// The index page for `summary` (the summary JSON's value), the drawn sections and, where
/// written, the lap-time (`laps`) and gate-margin (`margins`) figures.
pub fn index_html(
    title: &str,
    summary: &Value,
    sections: &[Section<'_>],
    laps: bool,
    margins: bool,
) -> String {
    let mut h = String::new();
    let t = html_escape(title);
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>slung report: {t}</title>\n<style>\
body{{font:15px/1.4 system-ui,sans-serif;margin:24px auto;max-width:1200px;padding:0 16px;color:#223}}\
table{{border-collapse:collapse;font-size:13px}}td,th{{border:1px solid #ccd;padding:2px 6px;text-align:right}}\
th{{background:#eef}}td:first-child{{text-align:left}}img{{max-width:100%;border:1px solid #dde;margin:6px 0}}\
figure{{margin:12px 0}}.scroll{{overflow-x:auto}}</style></head><body>\n<h1>slung report: {t}</h1>\n\
<p><a href=\"replay.html\"><b>3D replay</b></a> (every episode; opens offline) &middot; \
<a href=\"summary.json\">summary.json</a> (the object <code>--json</code> writes)</p>\n"
    );
    h.push_str("<h2>Summary</h2>\n<table>\n");
    let mut rows = Vec::new();
    flatten("", summary, &mut rows);
    for (k, v) in rows {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td></tr>",
            html_escape(&k),
            html_escape(&v)
        );
    }
    h.push_str("</table>\n");
    if laps {
        h.push_str(
            "<h2>Lap times, all episodes</h2>\n<figure><a href=\"lap_times.svg\">\
<img src=\"lap_times.png\" alt=\"lap-time histogram\"></a></figure>\n",
        );
    }
    if margins {
        h.push_str(
            "<h2>Margin to the gate frames, all passages</h2>\n<figure><a href=\"gate_margins.svg\">\
<img src=\"gate_margins.png\" alt=\"payload margin to the frame per gate\"></a></figure>\n",
        );
    }
    for s in sections {
        let d = html_escape(s.dir);
        let _ = writeln!(
            h,
            "<h2>{}</h2>\n<p><a href=\"{d}/trajectory.csv\">trajectory.csv</a> (one row per control step) &middot; \
<a href=\"{d}/figures.json\">figures.json</a> (the plotted series)</p>",
            html_escape(&s.heading)
        );
        for (stem, caption) in &s.figures {
            let _ = writeln!(
                h,
                "<figure><a href=\"{d}/{stem}.svg\"><img src=\"{d}/{stem}.png\" alt=\"{c}\"></a>\
<figcaption>{c}</figcaption></figure>",
                c = html_escape(caption)
            );
        }
    }
    if let Some(Value::Array(per)) = summary.get("per_episode") {
        if let Some(Value::Object(first)) = per.first() {
            h.push_str("<h2>Episodes</h2>\n<div class=\"scroll\"><table>\n<tr>");
            for k in first.keys() {
                let _ = write!(h, "<th>{}</th>", html_escape(k));
            }
            h.push_str("</tr>\n");
            for e in per {
                h.push_str("<tr>");
                for k in first.keys() {
                    let _ = write!(
                        h,
                        "<td>{}</td>",
                        html_escape(&e.get(k).map(cell).unwrap_or_default())
                    );
                }
                h.push_str("</tr>\n");
            }
            h.push_str("</table></div>\n");
        }
    }
    h.push_str("</body></html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summary_rows_flatten_nested_figures_and_skip_episodes() {
        let v: Value = serde_json::json!({
            "task": "race3", "crashes": 0,
            "first_lap_s": {"best": 5.847, "median": null},
            "per_episode": [{"episode": 0, "lap_times_s": [6.1, 6.25]}]
        });
        let mut rows = Vec::new();
        flatten("", &v, &mut rows);
        assert!(rows.contains(&("first_lap_s.best".into(), "5.847".into())));
        assert!(rows.contains(&("first_lap_s.median".into(), "-".into())));
        assert!(rows.iter().all(|(k, _)| !k.starts_with("per_episode")));
        let page = index_html("race3 <x>", &v, &[], true, true);
        assert!(page.contains("race3 &lt;x&gt;") && page.contains("6.100 6.250"));
        assert!(page.contains("href=\"replay.html\""));
    }
}
