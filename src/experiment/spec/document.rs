//! The spec as toml's spanned document: positions of keys and values, the
//! dotted key path at a position, and the `[quick]` overrides merged in.

use super::ExperimentError;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;
use toml::de::{DeTable, DeValue};

// Reading: the document is toml's spanned tree; `[quick]` merges into it, the
// plain tables are read by serde (errors keep their spans), and methods are
// walked by hand, since their keys are the parameter groups' (`crate::params`).

pub(super) type Table<'i> = DeTable<'i>;
pub(super) type Node<'i> = Spanned<DeValue<'i>>;

pub(super) struct Src<'a> {
    pub(super) path: &'a Path,
    pub(super) text: &'a str,
}

impl Src<'_> {
    pub(super) fn err(
        &self,
        span: &Range<usize>,
        key: &str,
        message: impl Into<String>,
    ) -> ExperimentError {
        ExperimentError::Spec {
            path: self.path.to_path_buf(),
            line: line_of(self.text, span.start),
            key: key.to_string(),
            message: message.into(),
        }
    }

    /// A serde error of reading `root`, keyed by the deepest key at its span.
    pub(super) fn serde_err(&self, root: &Table, e: toml::de::Error) -> ExperimentError {
        let span = e.span().unwrap_or(0..0);
        let key = deepest_key(root, span.start, "")
            .map(|(k, _)| k)
            .unwrap_or_else(|| key_at(self.text, span.start));
        self.err(&span, &key, e.message().trim())
    }
}

/// 1-based line of byte `offset`.
pub(super) fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    1 + text.as_bytes()[..end]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// The key written on the line of `offset`, for syntax errors (empty if none).
pub(super) fn key_at(text: &str, offset: usize) -> String {
    let end = offset.min(text.len());
    let start = text[..end].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    match line.split_once('=') {
        Some((k, _)) => k.trim().to_string(),
        None => line.trim().to_string(),
    }
}

pub(super) fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// The dotted path (`method[0].sweep.omega`) of the deepest key or value whose
/// span holds `offset`, with its depth.
pub(super) fn deepest_key(table: &Table, offset: usize, prefix: &str) -> Option<(String, usize)> {
    let holds = |s: Range<usize>| s.start <= offset && offset < s.end.max(s.start + 1);
    let mut best: Option<(String, usize)> = None;
    let mut keep = |c: Option<(String, usize)>| {
        if let Some(c) = c {
            if best.as_ref().is_none_or(|b| c.1 > b.1) {
                best = Some(c);
            }
        }
    };
    for (k, v) in table.iter() {
        let key = join(prefix, k.get_ref());
        let depth = key.matches(['.', '[']).count() + 1;
        if holds(k.span()) || holds(v.span()) {
            keep(Some((key.clone(), depth)));
        }
        keep(deepest_in(v, offset, &key));
    }
    best
}

pub(super) fn deepest_in(v: &Node, offset: usize, key: &str) -> Option<(String, usize)> {
    match v.get_ref() {
        DeValue::Table(t) => deepest_key(t, offset, key),
        DeValue::Array(a) => a
            .iter()
            .enumerate()
            .filter_map(|(i, item)| {
                let k = format!("{key}[{i}]");
                let s = item.span();
                let here = (s.start <= offset && offset < s.end)
                    .then(|| (k.clone(), k.matches(['.', '[']).count() + 1));
                deepest_in(item, offset, &k).or(here)
            })
            .max_by_key(|c| c.1),
        _ => None,
    }
}

pub(super) fn type_name(v: &DeValue) -> &'static str {
    match v {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

/// The value as `toml::Value` (`None` for dates and out-of-range numbers).
pub(super) fn to_toml(v: &DeValue) -> Option<toml::Value> {
    Some(match v {
        DeValue::String(s) => toml::Value::String(s.to_string()),
        DeValue::Integer(i) => {
            toml::Value::Integer(i64::from_str_radix(i.as_str(), i.radix()).ok()?)
        }
        DeValue::Float(f) => toml::Value::Float(f.as_str().parse().ok()?),
        DeValue::Boolean(b) => toml::Value::Boolean(*b),
        DeValue::Datetime(_) => return None,
        DeValue::Array(a) => toml::Value::Array(
            a.iter()
                .map(|x| to_toml(x.get_ref()))
                .collect::<Option<_>>()?,
        ),
        DeValue::Table(t) => toml::Value::Table(
            t.iter()
                .map(|(k, x)| Some((k.get_ref().to_string(), to_toml(x.get_ref())?)))
                .collect::<Option<_>>()?,
        ),
    })
}

/// Merges `over` into `base`: tables key by key, recursively; anything else replaces.
pub(super) fn merge<'i>(base: &mut Node<'i>, over: Node<'i>) {
    let over_span = over.span();
    match (base.get_mut(), over.into_inner()) {
        (DeValue::Table(b), DeValue::Table(o)) => merge_tables(b, o),
        (_, value) => *base = Spanned::new(over_span, value),
    }
}

pub(super) fn merge_tables<'i>(base: &mut Table<'i>, over: Table<'i>) {
    for (k, v) in over {
        match base.get_mut(k.get_ref().as_ref()) {
            Some(slot) => merge(slot, v),
            None => {
                base.insert(k, v);
            }
        }
    }
}

pub(super) fn apply_quick<'i>(
    src: &Src,
    root: &mut Table<'i>,
    quick: Node<'i>,
) -> Result<(), ExperimentError> {
    let span = quick.span();
    let DeValue::Table(entries) = quick.into_inner() else {
        return Err(src.err(&span, "quick", "must be a table of overrides"));
    };
    for (key, value) in entries {
        // `quick.method.NAME` / `quick.scene.NAME` merge into one entry; a
        // whole array (`[[quick.scene]]`) replaces the list, like any value.
        let name = key.get_ref().to_string();
        let array_key = match (name.as_str(), value.get_ref()) {
            ("method" | "scene", DeValue::Table(_)) => Some(name.clone()),
            _ => None,
        };
        let Some(ak) = array_key else {
            let mut over = Table::new();
            over.insert(key, value);
            merge_tables(root, over);
            continue;
        };
        let DeValue::Table(named) = value.into_inner() else {
            unreachable!("matched a table above");
        };
        for (entry, over) in named {
            let path = format!("quick.{ak}.{}", entry.get_ref());
            let items = match root.get_mut(ak.as_str()).map(|n| n.get_mut()) {
                Some(DeValue::Array(items)) => items,
                _ => {
                    return Err(src.err(
                        &entry.span(),
                        &path,
                        format!("the spec has no [[{ak}]] entries"),
                    ));
                }
            };
            let item = items.iter_mut().find(|it| {
                it.get_ref()
                    .as_table()
                    .and_then(|t| t.get("name"))
                    .and_then(|n| n.get_ref().as_str())
                    == Some(entry.get_ref().as_ref())
            });
            let Some(item) = item else {
                return Err(src.err(
                    &entry.span(),
                    &path,
                    format!("no [[{ak}]] is named `{}`", entry.get_ref()),
                ));
            };
            merge(item, over);
        }
    }
    Ok(())
}
