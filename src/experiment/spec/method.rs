//! The `[[method]]` tables and `[defaults]`: walked by hand on the spanned
//! document, since their keys are the parameter groups' (`crate::params`),
//! with sweeps expanded and every value checked where it was written.

use super::document::{Node, Src, Table, to_toml, type_name};
use super::*;
use crate::params::MethodParams;
use std::ops::Range;
use toml::Spanned;
use toml::de::DeValue;

/// A parameter as written: its key path, where, and its value.
#[derive(Clone, Debug)]
pub(super) struct Written {
    key: String,
    span: Range<usize>,
    value: ParamValue,
}

/// A spec value as a parameter value (numbers, strings and booleans only).
fn param_value(src: &Src, key: &str, node: &Node) -> Result<ParamValue, ExperimentError> {
    let value = match to_toml(node.get_ref()) {
        Some(toml::Value::Boolean(b)) => ParamValue::Bool(b),
        Some(toml::Value::Integer(i)) => ParamValue::Int(i),
        Some(toml::Value::Float(f)) => ParamValue::Real(f),
        Some(toml::Value::String(s)) => ParamValue::Text(s),
        _ => {
            return Err(src.err(
                &node.span(),
                key,
                format!(
                    "expected a number, a string or a boolean, found {}",
                    type_name(node.get_ref())
                ),
            ));
        }
    };
    Ok(value)
}

/// `[defaults]`: each key must be one some method kind takes.
pub(super) fn read_defaults(
    src: &Src,
    root: &Table,
) -> Result<Vec<(String, Written)>, ExperimentError> {
    let Some(node) = root.get("defaults") else {
        return Ok(Vec::new());
    };
    let DeValue::Table(t) = node.get_ref() else {
        return Err(src.err(&node.span(), "defaults", "expected a table of parameters"));
    };
    let mut all: Vec<String> = MethodKind::ALL.iter().flat_map(|k| k.keys()).collect();
    all.sort();
    all.dedup();
    let mut out = Vec::new();
    for (k, v) in t.iter() {
        let key = format!("defaults.{}", k.get_ref());
        if !all.iter().any(|a| a == k.get_ref().as_ref()) {
            return Err(src.err(
                &k.span(),
                &key,
                format!("unknown parameter; expected one of: {}", all.join(", ")),
            ));
        }
        let value = param_value(src, &key, v)?;
        out.push((
            k.get_ref().to_string(),
            Written {
                key,
                span: v.span(),
                value,
            },
        ));
    }
    Ok(out)
}

/// `w` with an integer written for a real-valued key widened to a real, so
/// that `2048` and `2048.0` are one value (in tables and cell ids alike).
fn typed(kind: MethodKind, key: &str, mut w: Written) -> Written {
    if let ParamValue::Int(i) = w.value {
        if !MethodParams::is_integer(kind, key) {
            w.value = ParamValue::Real(i as Real);
        }
    }
    w
}

fn as_table(params: &BTreeMap<String, ParamValue>) -> toml::Table {
    params
        .iter()
        .map(|(k, v)| (k.clone(), v.to_toml()))
        .collect()
}

pub(super) fn read_method(
    src: &Src,
    i: usize,
    node: &Node,
    defaults: &[(String, Written)],
) -> Result<(MethodSpec, Range<usize>), ExperimentError> {
    let path = format!("method[{i}]");
    let DeValue::Table(t) = node.get_ref() else {
        return Err(src.err(
            &node.span(),
            &path,
            format!("expected a table, found {}", type_name(node.get_ref())),
        ));
    };
    let string = |k: &str| -> Result<(String, Range<usize>), ExperimentError> {
        let key = format!("{path}.{k}");
        let Some(v) = t.get(k) else {
            return Err(src.err(&node.span(), &key, "missing required key"));
        };
        match v.get_ref().as_str() {
            Some(s) => Ok((s.to_string(), v.span())),
            None => Err(src.err(
                &v.span(),
                &key,
                format!("expected a string, found {}", type_name(v.get_ref())),
            )),
        }
    };
    let (name, span) = string("name")?;
    let (kind_name, kind_span) = string("kind")?;
    let kind: MethodKind = kind_name
        .parse()
        .map_err(|e: crate::params::UnknownMethod| {
            src.err(&kind_span, &format!("{path}.kind"), e.to_string())
        })?;
    let unknown = |at: &Range<usize>, key: &str| {
        src.err(
            at,
            key,
            format!(
                "unknown key for method kind `{kind}`; expected name, kind, sweep or one of: {}",
                kind.keys().join(", ")
            ),
        )
    };

    // Fixed values: the spec's defaults the kind takes, then the method's own.
    let mut written: BTreeMap<String, Written> = defaults
        .iter()
        .filter(|(k, _)| kind.group_of(k).is_some())
        .map(|(k, w)| (k.clone(), typed(kind, k, w.clone())))
        .collect();
    let mut entries: Vec<_> = t.iter().collect();
    entries.sort_by_key(|(k, _)| k.span().start);
    let mut sweep_node = None;
    for (k, v) in entries {
        let key = format!("{path}.{}", k.get_ref());
        match k.get_ref().as_ref() {
            "name" | "kind" => {}
            "sweep" => sweep_node = Some(v),
            p if kind.group_of(p).is_none() => return Err(unknown(&k.span(), &key)),
            p => {
                let value = param_value(src, &key, v)?;
                let w = Written {
                    key,
                    span: v.span(),
                    value,
                };
                written.insert(p.to_string(), typed(kind, p, w));
            }
        }
    }

    // Sweeps, in file order, each value with where it was written.
    let mut sweeps: Vec<(String, Vec<Written>)> = Vec::new();
    if let Some(sn) = sweep_node {
        let DeValue::Table(st) = sn.get_ref() else {
            return Err(src.err(
                &sn.span(),
                &format!("{path}.sweep"),
                "expected a table of sweeps",
            ));
        };
        let mut entries: Vec<_> = st.iter().collect();
        entries.sort_by_key(|(k, _)| k.span().start);
        for (k, v) in entries {
            let p = k.get_ref().to_string();
            let key = format!("{path}.sweep.{p}");
            if kind.group_of(&p).is_none() {
                return Err(unknown(&k.span(), &key));
            }
            if t.contains_key(p.as_str()) {
                return Err(src.err(
                    &k.span(),
                    &key,
                    "this parameter is also swept; give it in one place",
                ));
            }
            written.remove(&p);
            let values = read_sweep(src, kind, &p, &key, v)?;
            let values = values.into_iter().map(|w| typed(kind, &p, w)).collect();
            sweeps.push((p.clone(), values));
        }
    }

    // Check the fixed values, then each swept value with the others at their
    // first values, naming where the refused key was written.
    let fixed: BTreeMap<String, ParamValue> = written
        .iter()
        .map(|(k, w)| (k.clone(), w.value.clone()))
        .collect();
    // A refused key is named where it was written: the swept value being
    // checked, else the fixed value, else the method.
    let check = |params: &BTreeMap<String, ParamValue>, at: Option<(&str, &Written)>| {
        MethodParams::from_table(kind, &as_table(params)).map_err(|e| {
            let w = at
                .filter(|(p, _)| *p == e.key)
                .map(|(_, w)| w)
                .or_else(|| written.get(&e.key));
            match w {
                Some(w) => src.err(&w.span, &w.key, e.message),
                None => src.err(&span, &format!("{path}.{}", e.key), e.message),
            }
        })
    };
    let mut base = fixed.clone();
    for (p, values) in &sweeps {
        base.insert(p.clone(), values[0].value.clone());
    }
    check(&base, None)?;
    for (p, values) in &sweeps {
        for w in values {
            let mut params = base.clone();
            params.insert(p.clone(), w.value.clone());
            check(&params, Some((p, w)))?;
        }
    }
    Ok((
        MethodSpec {
            name,
            kind,
            fixed,
            sweep: sweeps
                .into_iter()
                .map(|(p, values)| (p, values.into_iter().map(|w| w.value).collect()))
                .collect(),
        },
        span,
    ))
}

/// The values of one sweep: a non-empty list, or `{ from, to, steps, scale }`
/// (integer keys round each step).
fn read_sweep(
    src: &Src,
    kind: MethodKind,
    param: &str,
    key: &str,
    node: &Node,
) -> Result<Vec<Written>, ExperimentError> {
    let span = node.span();
    match node.get_ref() {
        DeValue::Array(items) => {
            if items.is_empty() {
                return Err(src.err(&span, key, "empty sweep: give at least one value"));
            }
            items
                .iter()
                .enumerate()
                .map(|(j, it)| {
                    let k = format!("{key}[{j}]");
                    Ok(Written {
                        value: param_value(src, &k, it)?,
                        key: k,
                        span: it.span(),
                    })
                })
                .collect()
        }
        DeValue::Table(t) => {
            #[derive(Deserialize)]
            #[serde(deny_unknown_fields)]
            struct Range {
                from: Spanned<Real>,
                to: Spanned<Real>,
                steps: Spanned<u64>,
                #[serde(default)]
                scale: Scale,
            }
            #[derive(Default, Deserialize, PartialEq)]
            #[serde(rename_all = "kebab-case")]
            enum Scale {
                #[default]
                Linear,
                Log,
            }
            let r = Range::deserialize(toml::de::ValueDeserializer::from(node.clone()))
                .map_err(|e| src.serde_err(t, e))
                .map_err(|e| match e {
                    ExperimentError::Spec {
                        path,
                        line,
                        key: k,
                        message,
                    } => ExperimentError::Spec {
                        path,
                        line,
                        key: if k.is_empty() {
                            key.to_string()
                        } else {
                            format!("{key}.{k}")
                        },
                        message,
                    },
                    other => other,
                })?;
            let n = *r.steps.get_ref();
            let (a, b) = (*r.from.get_ref(), *r.to.get_ref());
            if n == 0 {
                return Err(src.err(
                    &r.steps.span(),
                    &format!("{key}.steps"),
                    "empty sweep: steps must be at least 1",
                ));
            }
            if n == 1 && a != b {
                return Err(src.err(
                    &r.steps.span(),
                    &format!("{key}.steps"),
                    "steps = 1 needs from = to",
                ));
            }
            if r.scale == Scale::Log && (a <= 0.0 || b <= 0.0) {
                return Err(src.err(
                    &r.from.span(),
                    &format!("{key}.from"),
                    "a log sweep needs positive ends",
                ));
            }
            let integer = MethodParams::is_integer(kind, param);
            let value = |v: Real| {
                if integer {
                    ParamValue::Int(v.round() as i64)
                } else {
                    // 6 significant digits, so tables read 1.1, not 1.1000000000000001.
                    ParamValue::Real(round_sig(v, 6))
                }
            };
            // The ends first, each on its own line, then the steps between.
            let mut out = vec![
                Written {
                    key: format!("{key}.from"),
                    span: r.from.span(),
                    value: value(a),
                },
                Written {
                    key: format!("{key}.to"),
                    span: r.to.span(),
                    value: value(b),
                },
            ];
            let mut values: Vec<ParamValue> = Vec::new();
            for k in 0..n {
                let t = if n == 1 {
                    0.0
                } else {
                    k as Real / (n - 1) as Real
                };
                let v = if r.scale == Scale::Log {
                    (a.ln() + t * (b.ln() - a.ln())).exp()
                } else {
                    a + t * (b - a)
                };
                let v = value(v);
                if values.last() != Some(&v) {
                    values.push(v);
                }
            }
            let (from, to) = (out.remove(0), out.remove(0));
            Ok(values
                .into_iter()
                .enumerate()
                .map(|(j, v)| {
                    let at = if j == 0 { &from } else { &to };
                    Written {
                        key: at.key.clone(),
                        span: at.span.clone(),
                        value: v,
                    }
                })
                .collect())
        }
        other => Err(src.err(
            &span,
            key,
            format!(
                "expected a list of values or {{ from, to, steps, scale }}, found {}",
                type_name(other)
            ),
        )),
    }
}

fn round_sig(v: Real, digits: i32) -> Real {
    if v == 0.0 || !v.is_finite() {
        return v;
    }
    let mag = v.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits - 1 - mag);
    (v * scale).round() / scale
}
