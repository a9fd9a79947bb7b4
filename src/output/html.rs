//! A self-contained HTML document: sections of paragraphs, tables and inline
//! SVG figures, no external resources, so the file opens anywhere. A small
//! script stamps on `<body>` how many figures rendered and any script error,
//! which the headless-browser test reads.

use std::fmt::Write;

pub struct Document {
    pub title: String,
    pub subtitle: String,
    pub sections: Vec<Section>,
}

pub struct Section {
    pub id: String,
    pub title: String,
    pub blocks: Vec<Block>,
}

pub enum Block {
    Paragraph(String),
    /// A highlighted one-line finding.
    Callout(String),
    Table {
        caption: String,
        headers: Vec<String>,
        rows: Vec<Vec<String>>,
    },
    /// Inline SVG markup and its caption.
    Figure {
        svg: String,
        caption: String,
    },
    Code(String),
}

impl Section {
    pub fn new(id: &str, title: &str) -> Section {
        Section { id: id.into(), title: title.into(), blocks: Vec::new() }
    }
    pub fn paragraph(&mut self, text: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Paragraph(text.into()));
        self
    }
    pub fn callout(&mut self, text: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Callout(text.into()));
        self
    }
    pub fn table(&mut self, caption: &str, headers: &[&str], rows: Vec<Vec<String>>) -> &mut Self {
        self.blocks.push(Block::Table {
            caption: caption.into(),
            headers: headers.iter().map(|h| h.to_string()).collect(),
            rows,
        });
        self
    }
    /// Adds the figure if there is one; a missing figure becomes a visible note.
    pub fn figure(&mut self, svg: Option<String>, caption: &str) -> &mut Self {
        match svg {
            Some(svg) => self.blocks.push(Block::Figure { svg, caption: caption.into() }),
            None => self.blocks.push(Block::Callout(format!("Figure missing: {caption}"))),
        }
        self
    }
    pub fn code(&mut self, text: impl Into<String>) -> &mut Self {
        self.blocks.push(Block::Code(text.into()));
        self
    }
}

pub fn escape(text: &str) -> String {
    let mut s = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => s.push_str("&amp;"),
            '<' => s.push_str("&lt;"),
            '>' => s.push_str("&gt;"),
            '"' => s.push_str("&quot;"),
            _ => s.push(c),
        }
    }
    s
}

/// The `<svg …>…</svg>` element of an SVG file, without its XML prolog.
pub fn svg_element(file_text: &str) -> Option<String> {
    let start = file_text.find("<svg")?;
    let end = file_text.rfind("</svg>")? + "</svg>".len();
    (end > start).then(|| file_text[start..end].to_string())
}

const STYLE: &str =
    "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}\
h1{margin-bottom:.2em}h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:2em}\
.subtitle{color:#555;margin-top:0}nav a{margin-right:1em}\
table{border-collapse:collapse;margin:1em 0;font-size:.92em}caption{text-align:left;font-weight:600;padding:.3em 0}\
th,td{border:1px solid #ccc;padding:.3em .6em;text-align:left;vertical-align:top}th{background:#f3f3f3}\
figure{margin:1.2em 0;display:inline-block;width:48%;min-width:420px;vertical-align:top}\
figure svg{width:100%;height:auto;border:1px solid #eee}figcaption{font-size:.9em;color:#444}\
.callout{background:#fff6dd;border-left:4px solid #e0a800;padding:.5em .8em}\
pre{background:#f6f6f6;padding:.6em;overflow-x:auto;font-size:.85em}";

const SCRIPT: &str = "window.addEventListener('error',function(e){document.body.dataset.errors=(document.body.dataset.errors||'')+e.message+';'});\
window.addEventListener('load',function(){var s=document.querySelectorAll('figure svg'),n=0;\
for(var i=0;i<s.length;i++){var b=s[i].getBoundingClientRect();if(b.width>0&&b.height>0&&s[i].childElementCount>0)n++;}\
document.body.dataset.figures=s.length;document.body.dataset.figuresRendered=n;});";

pub fn render(doc: &Document) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n",
        escape(&doc.title)
    );
    let _ = write!(h, "<h1>{}</h1>\n<p class=\"subtitle\">{}</p>\n<nav>", escape(&doc.title), escape(&doc.subtitle));
    for s in &doc.sections {
        let _ = write!(h, "<a href=\"#{}\">{}</a>", escape(&s.id), escape(&s.title));
    }
    h.push_str("</nav>\n");
    for s in &doc.sections {
        let _ = write!(h, "<section id=\"{}\">\n<h2>{}</h2>\n", escape(&s.id), escape(&s.title));
        for b in &s.blocks {
            match b {
                Block::Paragraph(t) => {
                    let _ = writeln!(h, "<p>{}</p>", escape(t));
                }
                Block::Callout(t) => {
                    let _ = writeln!(h, "<p class=\"callout\">{}</p>", escape(t));
                }
                Block::Code(t) => {
                    let _ = writeln!(h, "<pre>{}</pre>", escape(t));
                }
                Block::Table { caption, headers, rows } => {
                    let _ = write!(h, "<table>\n<caption>{}</caption>\n<tr>", escape(caption));
                    for c in headers {
                        let _ = write!(h, "<th>{}</th>", escape(c));
                    }
                    h.push_str("</tr>\n");
                    for r in rows {
                        h.push_str("<tr>");
                        for c in r {
                            let _ = write!(h, "<td>{}</td>", escape(c));
                        }
                        h.push_str("</tr>\n");
                    }
                    h.push_str("</table>\n");
                }
                Block::Figure { svg, caption } => {
                    let _ = writeln!(h, "<figure>{svg}<figcaption>{}</figcaption></figure>", escape(caption));
                }
            }
        }
        h.push_str("</section>\n");
    }
    let _ = write!(h, "<script>{SCRIPT}</script>\n</body>\n</html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_svg_is_inlined_without_its_prolog() {
        let mut s = Section::new("a", "A & B");
        s.paragraph("x < y").figure(svg_element("<?xml version=\"1.0\"?>\n<svg viewBox=\"0 0 1 1\"><g/></svg>\n"), "f");
        s.figure(None, "the missing one");
        let html = render(&Document { title: "T".into(), subtitle: "s".into(), sections: vec![s] });
        assert!(html.contains("<h2>A &amp; B</h2>") && html.contains("<p>x &lt; y</p>"));
        assert!(html.contains("<figure><svg viewBox=\"0 0 1 1\"><g/></svg>"));
        assert!(!html.contains("<?xml"));
        assert!(html.contains("Figure missing: the missing one"));
    }
}
