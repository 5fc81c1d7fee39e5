//! Reading an `.osim` document: its elements, numbers and booleans with
//! errors that name the element path and the line, and OpenSim's
//! one-variable functions.

use roxmltree::Node;

use super::{OsimFunction, FUNCTION_CLASSES};
use crate::interop::opensim::{error, OsimError};

/// The document and its label, for errors with a line number.
#[derive(Clone, Copy)]
pub(super) struct Cx<'a, 'i> {
    pub file: &'a str,
    pub doc: &'a roxmltree::Document<'i>,
}

pub(super) type R<T> = Result<T, OsimError>;

pub(super) fn elements<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

pub(super) fn tag<'a>(n: Node<'a, '_>) -> &'a str {
    n.tag_name().name()
}

pub(super) fn name_of<'a>(n: Node<'a, '_>) -> &'a str {
    n.attribute("name").unwrap_or("")
}

/// The last component of a component path: "/jointset/knee_r/knee_angle_r"
/// -> "knee_angle_r".
pub(super) fn last_component(p: &str) -> &str {
    p.trim()
        .trim_end_matches('/')
        .rsplit('/')
        .next()
        .unwrap_or("")
}

impl<'a, 'i> Cx<'a, 'i> {
    pub(super) fn err(&self, n: Node, path: &str, msg: impl Into<String>) -> OsimError {
        let pos = self.doc.text_pos_at(n.range().start);
        error(
            self.file,
            path,
            format!("{} (line {})", msg.into(), pos.row),
        )
    }

    pub(super) fn child(&self, n: Node<'a, 'i>, t: &str) -> Option<Node<'a, 'i>> {
        elements(n).find(|c| tag(*c) == t)
    }

    pub(super) fn required(&self, n: Node<'a, 'i>, t: &str, path: &str) -> R<Node<'a, 'i>> {
        self.child(n, t)
            .ok_or_else(|| self.err(n, path, format!("missing required element <{t}>")))
    }

    pub(super) fn text(&self, n: Node<'a, 'i>) -> &'a str {
        n.text().unwrap_or("").trim()
    }

    pub(super) fn number(&self, n: Node, path: &str, s: &str, what: &str) -> R<f64> {
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            Ok(v) => Err(self.err(n, path, format!("{what}: {v} is not a finite number"))),
            Err(_) => Err(self.err(n, path, format!("{what}: \"{}\" is not a number", s.trim()))),
        }
    }

    pub(super) fn numbers(&self, n: Node<'a, 'i>, path: &str) -> R<Vec<f64>> {
        self.text(n)
            .split_whitespace()
            .enumerate()
            .map(|(i, s)| self.number(n, path, s, &format!("value {}", i + 1)))
            .collect()
    }

    pub(super) fn fixed<const N: usize>(&self, n: Node<'a, 'i>, path: &str) -> R<[f64; N]> {
        let v = self.numbers(n, path)?;
        v.as_slice()
            .try_into()
            .map_err(|_| self.err(n, path, format!("expected {N} numbers, found {}", v.len())))
    }

    pub(super) fn boolean(&self, n: Node<'a, 'i>, path: &str) -> R<bool> {
        match self.text(n).to_ascii_lowercase().as_str() {
            "true" | "1" => Ok(true),
            "false" | "0" => Ok(false),
            s => Err(self.err(n, path, format!("\"{s}\" is not true or false"))),
        }
    }
}

/// The one element inside a property element (`<x_location><SimmSpline/>`).
pub(super) fn single_element<'a, 'i>(
    cx: Cx<'a, 'i>,
    w: Node<'a, 'i>,
    path: &str,
) -> R<Node<'a, 'i>> {
    let mut it = elements(w);
    match (it.next(), it.next()) {
        (Some(f), None) => Ok(f),
        (None, _) => Err(cx.err(
            w,
            path,
            format!("no function inside; expected one of {FUNCTION_CLASSES}"),
        )),
        (Some(_), Some(_)) => Err(cx.err(
            w,
            path,
            "more than one element inside; expected one function",
        )),
    }
}

/// A function element (its tag is the class); `path` is its parent's path.
pub(super) fn function<'a, 'i>(cx: Cx<'a, 'i>, f: Node<'a, 'i>, parent: &str) -> R<OsimFunction> {
    let class = tag(f);
    let path = format!("{parent}/{class}");
    let num = |t: &str, default: f64| -> R<f64> {
        match cx.child(f, t) {
            Some(c) => cx.number(c, &format!("{path}/{t}"), cx.text(c), t),
            None => Ok(default),
        }
    };
    let list = |t: &str| -> R<Vec<f64>> {
        match cx.child(f, t) {
            Some(c) => cx.numbers(c, &format!("{path}/{t}")),
            None => Ok(Vec::new()),
        }
    };
    let out = match class {
        // Defaults: Constant.cpp value 0; LinearFunction.cpp [1, 0];
        // PolynomialFunction.h {1}; MultiplierFunction.cpp scale 1.
        "Constant" => OsimFunction::Constant(num("value", 0.0)?),
        "LinearFunction" => {
            let c = match cx.child(f, "coefficients") {
                Some(_) => list("coefficients")?,
                None => vec![1.0, 0.0],
            };
            if c.len() != 2 {
                return Err(cx.err(
                    f,
                    &format!("{path}/coefficients"),
                    format!(
                        "{} coefficients; a LinearFunction has 2 (slope, intercept)",
                        c.len()
                    ),
                ));
            }
            OsimFunction::Linear {
                slope: c[0],
                intercept: c[1],
            }
        }
        "PolynomialFunction" => match cx.child(f, "coefficients") {
            Some(_) => OsimFunction::Polynomial(list("coefficients")?),
            None => OsimFunction::Polynomial(vec![1.0]),
        },
        "SimmSpline" | "NaturalCubicSpline" | "natCubicSpline" => {
            let (x, y) = (list("x")?, list("y")?);
            if class == "SimmSpline" {
                OsimFunction::SimmSpline { x, y }
            } else {
                OsimFunction::NaturalCubicSpline { x, y }
            }
        }
        "MultiplierFunction" => {
            let w = cx.required(f, "function", &path)?;
            let inner_path = format!("{path}/function");
            let inner = function(cx, single_element(cx, w, &inner_path)?, &inner_path)?;
            OsimFunction::Multiplier {
                scale: num("scale", 1.0)?,
                inner: Box::new(inner),
            }
        }
        other => {
            return Err(cx.err(
                f,
                &path,
                format!(
                "function class {other} is not read; the supported classes are {FUNCTION_CLASSES}"
            ),
            ))
        }
    };
    out.curve().map_err(|e| cx.err(f, &path, e.to_string()))?;
    Ok(out)
}
