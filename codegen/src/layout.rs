//! Line layout as rustfmt writes it under the workspace's `rustfmt.toml`
//! (`max_width = 100`, `use_small_heuristics = "Max"`), for the few shapes of
//! expression that generated code uses, so that output is formatted without
//! running rustfmt.

/// Columns rustfmt fills.
pub const MAX_WIDTH: usize = 100;
/// Items up to this width may share a line in a broken array (rustfmt's
/// `short_array_element_width_threshold`).
const SHORT_ITEM: usize = 10;

/// An expression tree, just rich enough for the model static.
#[derive(Debug, Clone)]
pub enum Expr {
    /// Text that never breaks.
    Atom(String),
    /// `head(args…)`.
    Call(String, Vec<Expr>),
    /// `Name { field: value, … }`.
    Struct(String, Vec<(&'static str, Expr)>),
    /// `[items…]`.
    Array(Vec<Expr>),
}

impl Expr {
    /// An atom from anything printable.
    pub fn atom(text: impl Into<String>) -> Self {
        Self::Atom(text.into())
    }

    /// The expression on one line.
    pub fn flat(&self) -> String {
        match self {
            Self::Atom(s) => s.clone(),
            Self::Call(head, args) => format!("{head}({})", join(args.iter().map(Self::flat))),
            Self::Struct(name, fields) => {
                let fields = fields.iter().map(|(f, v)| format!("{f}: {}", v.flat()));
                format!("{name} {{ {} }}", join(fields))
            }
            Self::Array(items) => format!("[{}]", join(items.iter().map(Self::flat))),
        }
    }

    fn overflows(&self) -> bool {
        !matches!(self, Self::Atom(_))
    }

    /// The expression starting at column `used` of a line indented by
    /// `indent`, with `suffix` columns after it (a comma, a bracket).
    pub fn render(&self, indent: usize, used: usize, suffix: usize) -> String {
        let flat = self.flat();
        if used + flat.len() + suffix <= MAX_WIDTH {
            return flat;
        }
        let inner = indent + 4;
        match self {
            Self::Atom(_) => flat,
            Self::Call(head, args) => match args.as_slice() {
                [arg] if arg.overflows() => {
                    format!("{head}({})", arg.render(indent, used + head.len() + 1, suffix + 1))
                }
                _ => {
                    format!("{head}({})", vertical(args.iter().map(|a| (String::new(), a)), inner))
                }
            },
            Self::Struct(name, fields) => {
                let fields = fields.iter().map(|(f, v)| (format!("{f}: "), v));
                format!("{name} {{{}}}", vertical(fields, inner))
            }
            Self::Array(items) => match items.as_slice() {
                [item] if item.overflows() => {
                    format!("[{}]", item.render(indent, used + 1, suffix + 1))
                }
                _ => format!("[{}]", vertical(items.iter().map(|i| (String::new(), i)), inner)),
            },
        }
    }
}

/// One item per line at `inner`, each with a trailing comma, closing at `inner − 4`.
fn vertical<'e>(items: impl Iterator<Item = (String, &'e Expr)>, inner: usize) -> String {
    let mut out = String::from("\n");
    for (label, item) in items {
        let body = item.render(inner, inner + label.len(), 1);
        out.push_str(&format!("{:inner$}{label}{body},\n", ""));
    }
    out.push_str(&" ".repeat(inner - 4));
    out
}

fn join(items: impl Iterator<Item = String>) -> String {
    items.collect::<Vec<_>>().join(", ")
}

/// `head = [items];` for a top-level item whose array holds atoms: on one
/// line if it fits, else on the next line, else broken, packing short items
/// as many to a line as fit and longer ones one to a line.
pub fn atom_array_item(head: &str, items: &[String]) -> String {
    let flat = format!("[{}];", items.join(", "));
    if head.len() + 1 + flat.len() <= MAX_WIDTH {
        return format!("{head} {flat}\n");
    }
    if 4 + flat.len() <= MAX_WIDTH {
        return format!("{head}\n    {flat}\n");
    }
    let mut out = format!("{head} [\n");
    if items.iter().all(|i| i.len() <= SHORT_ITEM) {
        let mut line = String::new();
        for item in items {
            if !line.is_empty() && 4 + line.len() + 1 + item.len() + 1 > MAX_WIDTH {
                out.push_str(&format!("    {line}\n"));
                line.clear();
            }
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(item);
            line.push(',');
        }
        out.push_str(&format!("    {line}\n"));
    } else {
        for item in items {
            out.push_str(&format!("    {item},\n"));
        }
    }
    out.push_str("];\n");
    out
}
