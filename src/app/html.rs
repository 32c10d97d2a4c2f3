//! `report.html`: the model report to explore in a browser, opened from
//! disk without a network: the Markdown report's content (tables, pictures)
//! with sortable tables, beside an interactive 3D view of `model.glb`; a
//! module clicked in the view selects its table row, a row clicked lights
//! up its module.
//!
//! Input: the Markdown report and the bytes of `model.glb` → three files
//! in the run folder: `report.html`, `viewer.js` (three.js and our viewer,
//! `web/viewer.js`, bundled by build.rs from the npm registry's packages)
//! and `model.js` (the model as base64: a page opened from disk may load
//! scripts beside it but not fetch files). Invariants: no address outside
//! the folder; the same report gives the same bytes.

use crate::app::glb::module_node_name;
use crate::app::layout::{MODEL_JS, REPORT_HTML, VIEWER_JS};
use crate::app::pipeline::ModelReport;
use crate::foundation::error::Result;
use base64::Engine;
use pulldown_cmark::{html, CowStr, Event, HeadingLevel, Options, Parser, Tag, TagEnd};
use std::path::Path;

/// The bundle build.rs made of `web/viewer.js` and three.js.
const VIEWER_BUNDLE: &str = include_str!(concat!(env!("OUT_DIR"), "/viewer.js"));

/// Writes `report.html`, `viewer.js` and `model.js` into `dir`.
pub fn write_report_html(dir: &Path, report: &ModelReport, markdown: &str, glb: &[u8]) -> Result<()> {
    use crate::app::layout::write_text;
    write_text(&dir.join(VIEWER_JS), VIEWER_BUNDLE)?;
    let encoded = base64::engine::general_purpose::STANDARD.encode(glb);
    write_text(&dir.join(MODEL_JS), &format!("window.SWARMCAST_GLB = \"{encoded}\";\n"))?;
    write_text(&dir.join(REPORT_HTML), &page(report, markdown))
}

/// The Markdown as HTML, every module row marked with its node's name
/// (`data-node`) and every total row as such. HTML in the Markdown (an
/// element's name is the model file's) is shown as text, never run.
fn body(elements: &[&str], markdown: &str) -> String {
    let mut events: Vec<Event> = Vec::new();
    // Second-level headings: the classification, then one per finished
    // element in report order, then the totals and failures.
    let mut h2 = 0usize;
    let mut element: Option<&str> = None;
    // In a table: whether it is a module table (its first header "id");
    // the first cell's text of the row being read.
    let mut module_table = false;
    let mut in_head = false;
    let mut row_start: Option<usize> = None;
    let mut first_cell: Option<String> = None;
    // The attributes of the marked rows, by marker number.
    let mut marks: Vec<String> = Vec::new();
    for event in Parser::new_ext(markdown, Options::ENABLE_TABLES) {
        let event = match event {
            Event::Html(t) | Event::InlineHtml(t) => Event::Text(t),
            e => e,
        };
        match &event {
            Event::Start(Tag::Heading { level: HeadingLevel::H2, .. }) => {
                h2 += 1;
                element = h2.checked_sub(2).and_then(|k| elements.get(k)).copied();
            }
            Event::Text(t) | Event::Code(t) => {
                if let Some(cell) = &mut first_cell {
                    cell.push_str(t);
                }
            }
            Event::Start(Tag::TableHead) => {
                in_head = true;
                first_cell = Some(String::new());
            }
            Event::Start(Tag::TableRow) => {
                row_start = Some(events.len());
                first_cell = Some(String::new());
            }
            Event::End(TagEnd::TableCell) => {
                if let Some(cell) = first_cell.take() {
                    if in_head {
                        module_table = cell.trim() == "id";
                    } else if let Some(at) = row_start {
                        let mark = match (cell.trim().parse::<usize>(), element) {
                            (Ok(id), Some(e)) if module_table => {
                                Some(format!("data-node=\"{}\"", escape(&module_node_name(e, id))))
                            }
                            _ if cell.trim() == "total" => Some("class=\"total\"".into()),
                            _ => None,
                        };
                        if let Some(mark) = mark {
                            events.insert(at, Event::Html(CowStr::from(format!("<!--row {}-->", marks.len()))));
                            marks.push(mark);
                        }
                    }
                }
            }
            Event::End(TagEnd::TableHead) => in_head = false,
            Event::End(TagEnd::Table) => module_table = false,
            _ => {}
        }
        events.push(event);
    }
    let mut out = String::new();
    html::push_html(&mut out, events.into_iter());
    // Each marker (only ours: the Markdown's own HTML is text now) opens
    // the row after it with its attributes.
    let mut marked = String::with_capacity(out.len());
    let mut rest = out.as_str();
    while let Some(at) = rest.find("<!--row ") {
        marked.push_str(&rest[..at]);
        let after = &rest[at + "<!--row ".len()..];
        let end = after.find("-->");
        let mark = end.and_then(|end| after[..end].parse::<usize>().ok()).and_then(|i| marks.get(i));
        let (Some(end), Some(tr), Some(mark)) = (end, after.find("<tr>"), mark) else {
            rest = after;
            continue;
        };
        marked.push_str(&after[end + 3..tr]);
        marked.push_str(&format!("<tr {mark}>"));
        rest = &after[tr + 4..];
    }
    marked.push_str(rest);
    marked
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('"', "&quot;").replace('<', "&lt;").replace('>', "&gt;")
}

const STYLE: &str = r#"
body { margin: 0; font: 14px/1.45 system-ui, sans-serif; color: #222; display: grid; grid-template-columns: minmax(0, 1fr) 44vw; }
main { padding: 0 1.5em 3em; overflow-x: auto; }
#view { position: sticky; top: 0; height: 100vh; border-left: 1px solid #ccc; background: #f4f4f2; }
#model { width: 100%; height: calc(100vh - 2.2em); display: block; }
#pick { height: 2.2em; line-height: 2.2em; padding: 0 1em; font-size: 13px; color: #555; border-top: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6em 0 1.2em; font-size: 12px; }
th, td { border: 1px solid #ddd; padding: 2px 6px; white-space: nowrap; }
th { background: #eee; cursor: pointer; position: sticky; top: 0; }
th.sorted-up::after { content: " ▲"; } th.sorted-down::after { content: " ▼"; }
tr[data-node] { cursor: pointer; }
tr[data-node]:hover { background: #f6f3d8; }
tr.selected, tr.selected:hover { background: #ffe45c; }
tr.total { font-weight: 600; }
img { max-width: 100%; }
code { font-size: 12px; }
"#;

const SCRIPT: &str = r#"
(function () {
  const status = document.getElementById('pick');
  function markRow(name, scroll) {
    document.querySelectorAll('tr.selected').forEach((r) => r.classList.remove('selected'));
    status.textContent = name ? name : 'Click a module in the view or a row of a module table.';
    if (!name) return;
    const row = document.querySelector('tr[data-node="' + CSS.escape(name) + '"]');
    if (row) {
      row.classList.add('selected');
      if (scroll) row.scrollIntoView({ block: 'center' });
    }
  }
  const view = window.swarmcastViewer(document.getElementById('model'), window.SWARMCAST_GLB, (name) => markRow(name, true));
  window.swarmcast = { view, markRow };
  document.querySelectorAll('tr[data-node]').forEach((row) =>
    row.addEventListener('click', () => {
      view.select(row.dataset.node);
      markRow(row.dataset.node, false);
    }),
  );
  // Sortable tables: a header click sorts by its column (numbers as
  // numbers), again the other way; a total row stays last.
  document.querySelectorAll('table').forEach((table) => {
    const headers = table.tHead ? [...table.tHead.rows[0].cells] : [];
    headers.forEach((th, column) =>
      th.addEventListener('click', () => {
        const up = !th.classList.contains('sorted-up');
        headers.forEach((h) => h.classList.remove('sorted-up', 'sorted-down'));
        th.classList.add(up ? 'sorted-up' : 'sorted-down');
        const body = table.tBodies[0];
        const rows = [...body.rows];
        const key = (r) => {
          const text = r.cells[column] ? r.cells[column].textContent.trim() : '';
          const n = parseFloat(text.replace(/\s/g, ''));
          return Number.isNaN(n) ? text : n;
        };
        const totals = rows.filter((r) => r.classList.contains('total'));
        const sorted = rows.filter((r) => !r.classList.contains('total')).sort((a, b) => {
          const [x, y] = [key(a), key(b)];
          const c = typeof x === 'number' && typeof y === 'number' ? x - y : String(x).localeCompare(String(y));
          return up ? c : -c;
        });
        [...sorted, ...totals].forEach((r) => body.appendChild(r));
      }),
    );
  });
  markRow(null, false);
  view.ready.then(
    () => (document.body.dataset.ready = 'yes'),
    (e) => {
      document.body.dataset.ready = 'error';
      status.textContent = 'The 3D view could not load the model: ' + e;
    },
  );
})();
"#;

fn page(report: &ModelReport, markdown: &str) -> String {
    format!(
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>swarmcast report: {title}</title>\n<style>{STYLE}</style>\n</head>\n<body data-ready=\"no\">\n<main>\n{body}</main>\n<aside id=\"view\"><canvas id=\"model\"></canvas><div id=\"pick\"></div></aside>\n<script src=\"{VIEWER_JS}\"></script>\n<script src=\"{MODEL_JS}\"></script>\n<script>{SCRIPT}</script>\n</body>\n</html>\n",
        title = escape(&report.input.file),
        body = body(&report.elements.iter().map(|e| e.name.as_str()).collect::<Vec<_>>(), markdown),
    )
}

#[cfg(test)]
mod tests {
    use super::body;

    #[test]
    fn module_rows_are_marked_by_position_and_html_in_names_stays_text() {
        let name = "<img src=x onerror=alert(1)> <!--row 0--> *a*";
        let markdown = format!(
            "# report\n\n## Classification\n\n| element |\n|---|\n| {name} |\n\n## {name} (custom)\n\n\
             | id | mass kg |\n|---:|---:|\n| 0 | 5 |\n| 1 | 7 |\n| **total** | 12 |\n\n\
             | joint | mode |\n|---|---|\n| 0–1 | planar |\n\n## Totals\n\n| | modules |\n|---|---:|\n| 1 | 2 |\n"
        );
        let html = body(&[name], &markdown);
        assert!(!html.contains("<img"), "{html}");
        let node = |id: usize| {
            format!("<tr data-node=\"&lt;img src=x onerror=alert(1)&gt; &lt;!--row 0--&gt; *a*/module_{id}\">")
        };
        assert!(html.contains(&node(0)) && html.contains(&node(1)), "{html}");
        assert_eq!(html.matches("data-node").count(), 2, "only the module table's rows: {html}");
        assert_eq!(html.matches("<tr class=\"total\">").count(), 1, "{html}");
    }
}
