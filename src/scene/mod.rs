//! Scene loading: read, apply `--set` overrides, deserialise, validate,
//! build. Every problem comes back as a [`SceneError`] naming the file,
//! line:column and field, and saying what would be valid; nothing is
//! written and nothing panics on bad input.

pub mod body_file;
pub mod build;
pub mod memory;
pub mod ron_cst;
pub mod schema;
mod validate;
pub mod wall_shape;

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::engine::error::{SceneError, SceneIssue};
pub use build::{Built, BuiltBond, BuiltParticle, BuiltWall};
use schema::Scene;

/// Largest scene or body file accepted (a guard against reading a disk image by mistake).
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// RON options used for every file: `Some(x)` may be written as `x`, and a
/// variant wrapping a struct may be written `Name(field: ..)`.
pub fn ron_options() -> ron::Options {
    ron::Options::default()
        .with_default_extension(
            ron::extensions::Extensions::IMPLICIT_SOME
                | ron::extensions::Extensions::UNWRAP_VARIANT_NEWTYPES,
        )
        .with_recursion_limit(128)
}

/// A scene as loaded: its text (after overrides) and where it came from.
#[derive(Debug, Clone)]
pub struct SceneSource {
    pub path: PathBuf,
    /// Text after `--set` overrides.
    pub text: String,
    pub sets: Vec<String>,
}

/// A scene ready to spawn.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub source: SceneSource,
    pub scene: Scene,
    pub built: Built,
    /// Things worth saying that are not errors (e.g. a `--set` that
    /// replaced a whole block and so dropped fields the file gave).
    pub warnings: Vec<String>,
}

/// Read a text file with clear errors for missing files, directories,
/// devices and pipes (never opened blocking: only regular files are read),
/// oversized or non-UTF-8 content. A leading UTF-8 byte-order mark, which
/// editors add silently, is dropped (editors do not show it, so line:column
/// positions stay what the user sees).
pub fn read_text(path: &Path) -> Result<String, SceneError> {
    use crate::io::paths::InputError;
    let bytes = crate::io::paths::read_regular(path, MAX_FILE_BYTES).map_err(|e| {
        SceneError::plain(
            path,
            match e {
                InputError::NotFound => "file not found".to_string(),
                InputError::NotRegular("a directory") => {
                    "is a directory; expected a RON scene file".to_string()
                }
                InputError::NotRegular(k) => format!(
                    "is {k}, not a regular file; expected a RON scene file (only regular files are read)"
                ),
                InputError::TooBig(_) => format!(
                    "is larger than {} MiB, the limit for scene and body files",
                    MAX_FILE_BYTES >> 20
                ),
                InputError::Io(e) if e.kind() == std::io::ErrorKind::PermissionDenied => {
                    "permission denied".to_string()
                }
                InputError::Io(e) => format!("cannot read: {e}"),
            },
        )
    })?;
    let bytes = bytes
        .strip_prefix("\u{feff}".as_bytes())
        .map(<[u8]>::to_vec)
        .unwrap_or(bytes);
    String::from_utf8(bytes).map_err(|e| {
        let text =
            String::from_utf8_lossy(&e.as_bytes()[..e.utf8_error().valid_up_to()]).into_owned();
        let lc = ron_cst::line_col(&text, text.len());
        SceneError::single(SceneIssue {
            file: path.to_path_buf(),
            at: Some((lc.line, lc.col)),
            field: None,
            message: "not valid UTF-8".into(),
        })
    })
}

/// Parse and validate scene text without building it (no body files are
/// read): for files whose bodies do not exist yet (recipe stages).
pub fn check_text(path: &Path, text: &str) -> Result<Scene, SceneError> {
    let scene: Scene = parse(path, text)?;
    validate::scene(&scene, &Locator::for_text(path, text))?;
    Ok(scene)
}

/// Deserialise RON text, turning serde/ron errors into located issues.
pub fn parse<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, SceneError> {
    // `ron` rejects a byte-order mark at 1:1 (`read_text` drops it; this is
    // for text handed over directly).
    let unmarked;
    let text = match text.strip_prefix('\u{feff}') {
        Some(rest) => {
            // One blank: the CST counts the mark as one column, as ron now counts this.
            unmarked = format!(" {rest}");
            unmarked.as_str()
        }
        None => text,
    };
    let value = ron_options().from_str::<T>(text).map_err(|e| {
        let field = ron_cst::parse(text)
            .ok()
            .and_then(|root| path_at(&root, text, e.span.start.line, e.span.start.col));
        let at_char = byte_of(text, e.span.start.line, e.span.start.col)
            .and_then(|b| text[b..].chars().next());
        SceneError::single(SceneIssue {
            file: path.to_path_buf(),
            at: Some((e.span.start.line, e.span.start.col)),
            field,
            message: describe_ron_error(&e.code, at_char),
        })
    })?;
    if let Some(d) = ron_cst::parse(text)
        .ok()
        .as_ref()
        .and_then(ron_cst::duplicate_key)
    {
        let at = ron_cst::line_col(text, d.second.start);
        let first = ron_cst::line_col(text, d.first.start);
        let mut field = d.map.clone();
        field.push(ron_cst::PathSeg::Key(d.key.clone()));
        return Err(SceneError::single(SceneIssue {
            file: path.to_path_buf(),
            at: Some((at.line, at.col)),
            field: Some(ron_cst::display_path(&field)),
            message: format!(
                "the key {:?} is given twice in this map (first at {first}); each key may appear once — the last would silently win, while --set would change the first",
                d.key
            ),
        }));
    }
    Ok(value)
}

/// Rephrase the few ron messages whose wording would puzzle a user.
fn describe_ron_error(code: &ron::Error, at: Option<char>) -> String {
    match code {
        ron::Error::Eof => {
            "unexpected end of file (is a closing bracket missing, or was the file truncated?)"
                .into()
        }
        ron::Error::IntegerOutOfBounds => "integer out of range: this field takes a whole number ≥ 0 (an unsigned integer, such as a count, seed or number of steps)".into(),
        // `2.5` where a whole number is expected stops the parser at the '.'.
        ron::Error::ExpectedComma if at == Some('.') => {
            "expected a whole number (an integer such as 2), not a decimal".into()
        }
        _ => code.to_string(),
    }
}

/// Field path of the innermost CST node containing a line:col, for errors
/// that only come with a position.
fn path_at(root: &ron_cst::Node, text: &str, line: usize, col: usize) -> Option<String> {
    let byte = byte_of(text, line, col)?;
    let mut path = Vec::new();
    let mut node = root;
    'descend: loop {
        match &node.kind {
            ron_cst::NodeKind::Struct { fields, .. } => {
                for f in fields {
                    if f.name_span.start <= byte && byte <= f.value.span.end.max(f.name_span.end) {
                        path.push(ron_cst::PathSeg::Field(f.name.clone()));
                        node = &f.value;
                        continue 'descend;
                    }
                }
            }
            ron_cst::NodeKind::Tuple { items, .. } | ron_cst::NodeKind::List(items) => {
                for (i, it) in items.iter().enumerate() {
                    if it.span.start <= byte && byte <= it.span.end {
                        if matches!(node.kind, ron_cst::NodeKind::List(_)) || items.len() > 1 {
                            path.push(ron_cst::PathSeg::Index(i));
                        }
                        node = it;
                        continue 'descend;
                    }
                }
            }
            ron_cst::NodeKind::Map(entries) => {
                for (k, v) in entries {
                    if k.span.start <= byte && byte <= v.span.end {
                        let key = match &k.kind {
                            ron_cst::NodeKind::Str(s) | ron_cst::NodeKind::Ident(s) => s.clone(),
                            _ => break 'descend,
                        };
                        path.push(ron_cst::PathSeg::Key(key));
                        node = v;
                        continue 'descend;
                    }
                }
            }
            _ => {}
        }
        break;
    }
    (!path.is_empty()).then(|| ron_cst::display_path(&path))
}

fn byte_of(text: &str, line: usize, col: usize) -> Option<usize> {
    let mut l = 1;
    let mut c = 1;
    for (b, ch) in text.char_indices() {
        if l == line && c == col {
            return Some(b);
        }
        if ch == '\n' {
            l += 1;
            c = 1;
        } else {
            c += 1;
        }
    }
    (l == line && c == col).then_some(text.len())
}

/// Apply `--set path=value` overrides to the scene text.
pub fn apply_sets(path: &Path, text: &str, sets: &[String]) -> Result<String, SceneError> {
    apply_sets_noting(path, text, sets, &mut Vec::new())
}

/// [`apply_sets`], also noting overrides that replace a whole block and so
/// drop fields the file gave (`--set 'output=(vtk: true)'` loses `experiment`).
pub fn apply_sets_noting(
    path: &Path,
    text: &str,
    sets: &[String],
    warnings: &mut Vec<String>,
) -> Result<String, SceneError> {
    let mut t = text.to_string();
    let mut issues = Vec::new();
    for s in sets {
        match apply_one(path, &t, s, || defaults_tree(path, &t), warnings) {
            Ok(n) => t = n,
            Err(i) => issues.push(i),
        }
    }
    if issues.is_empty() {
        Ok(t)
    } else {
        Err(SceneError { issues })
    }
}

/// One `--set` applied to `t`. `defaults`: `t`'s scene as serde writes it
/// back (asked for only once the path parses).
fn apply_one(
    path: &Path,
    t: &str,
    s: &str,
    defaults: impl FnOnce() -> Option<ron_cst::Node>,
    warnings: &mut Vec<String>,
) -> Result<String, SceneIssue> {
    let Some((p, v)) = s.split_once('=') else {
        return Err(SceneIssue {
            file: PathBuf::from("--set"),
            at: None,
            field: None,
            message: format!("`{s}` is not of the form path.to.field=VALUE"),
        });
    };
    let segs = ron_cst::parse_path(p.trim()).map_err(|e| SceneIssue {
        file: PathBuf::from("--set"),
        at: None,
        field: Some(p.trim().to_string()),
        message: e.to_string(),
    })?;
    let defaults = defaults();
    match ron_cst::set_value_with(t, &segs, v.trim(), defaults.as_ref()) {
        Ok(n) => {
            if let Some((dropped, kept)) = ron_cst::dropped_fields(t, &segs, v.trim()) {
                warnings.push(format!(
                    "`--set {s}` replaces all of `{}`, dropping {} that {} gives; to change one field only, set that field (e.g. --set {}.{}=…)",
                    p.trim(),
                    dropped.iter().map(|f| format!("`{f}`")).collect::<Vec<_>>().join(", "),
                    path.display(),
                    p.trim(),
                    kept.unwrap_or_else(|| dropped[0].clone())
                ));
            }
            Ok(n)
        }
        Err(e) => Err(SceneIssue {
            file: PathBuf::from("--set"),
            at: None,
            field: Some(p.trim().to_string()),
            message: format!("{} (in {})", e.message, path.display()),
        }),
    }
}

/// The scene as serde writes it back, with every defaulted field spelt out:
/// it tells `--set` which missing blocks are structs it may create.
fn defaults_tree(path: &Path, text: &str) -> Option<ron_cst::Node> {
    scene_tree(&parse(path, text).ok()?)
}

fn scene_tree(scene: &Scene) -> Option<ron_cst::Node> {
    ron_cst::parse(&ron::to_string(scene).ok()?).ok()
}

/// Load, override, validate and build a scene. Errors caused by an
/// override name the `--set` rather than a position in the edited text.
pub fn load(path: &Path, sets: &[String]) -> Result<Loaded, SceneError> {
    let original = read_text(path)?;
    load_str(path, &original, sets)
}

/// Load scene text as if it had been read from `path` (body files resolve
/// relative to `path`'s directory). Tests and generated scenes use this.
pub fn load_str(path: &Path, original: &str, sets: &[String]) -> Result<Loaded, SceneError> {
    let mut warnings = Vec::new();
    // The file must stand on its own; then each override is applied and
    // re-parsed in turn, so an error it causes is blamed on that `--set`.
    let mut scene: Scene = parse(path, original)?;
    let mut text = original.to_string();
    for s in sets {
        let step = apply_one(path, &text, s, || scene_tree(&scene), &mut warnings)
            .map_err(|i| SceneError { issues: vec![i] })
            .and_then(|next| match parse::<Scene>(path, &next) {
                Ok(sc) => Ok((next, sc)),
                Err(e) => Err(blame_sets(e, std::slice::from_ref(s), path, original, true)),
            });
        match step {
            Ok((next, sc)) => (text, scene) = (next, sc),
            // Every malformed override is reported at once, before any
            // error one of them causes (the sweep of all of them fails
            // where this one did, or earlier).
            Err(e) => return Err(apply_sets(path, original, sets).err().unwrap_or(e)),
        }
    }
    let source = SceneSource {
        path: path.to_path_buf(),
        text,
        sets: sets.to_vec(),
    };
    let locate = Locator::new(&source);
    validate::scene(&scene, &locate).map_err(|e| blame_sets(e, sets, path, original, false))?;
    let built = build::build(&scene, &source, &locate)
        .map_err(|e| blame_sets(e, sets, path, original, false))?;
    Ok(Loaded {
        source,
        scene,
        built,
        warnings,
    })
}

/// Attribute issues to the `--set` that caused them. A field the file
/// already had keeps its file position (the value was replaced in place); a
/// field the override added has no position in the file and is reported as
/// the override's. `all`: every issue comes from these sets (a parse error
/// right after applying one).
fn blame_sets(
    mut e: SceneError,
    sets: &[String],
    path: &Path,
    original: &str,
    all: bool,
) -> SceneError {
    let orig = Locator::for_text(path, original);
    for i in &mut e.issues {
        for s in sets {
            let p = s.split_once('=').map_or(s.as_str(), |p| p.0).trim();
            let canon = ron_cst::parse_path(p)
                .map(|v| ron_cst::display_path(&v))
                .unwrap_or_else(|_| p.to_string());
            let hit = all
                || i.field.as_ref().is_some_and(|f| {
                    *f == canon
                        || f.starts_with(&format!("{canon}."))
                        || f.starts_with(&format!("{canon}["))
                });
            if !hit {
                continue;
            }
            match orig.position_exact(&canon) {
                Some(at) => {
                    i.at = if all { Some(at) } else { i.at.or(Some(at)) };
                    i.field = Some(i.field.clone().unwrap_or(canon.clone()));
                    i.message = format!("set by `--set {s}`: {}", i.message);
                }
                None => {
                    i.file = PathBuf::from("--set");
                    i.at = None;
                    i.field = Some(canon.clone());
                    i.message =
                        format!("`--set {s}` (overriding {}): {}", path.display(), i.message);
                }
            }
            break;
        }
    }
    e
}

/// Turns field paths into located issues for one file.
pub struct Locator {
    pub file: PathBuf,
    /// The syntax tree, parsed on the first issue: a file that loads
    /// cleanly (every run of a sweep) never needs it, and parsing it cost a
    /// quarter of loading a scene with a body file.
    root: std::sync::OnceLock<Option<ron_cst::Node>>,
    text: String,
}

impl Locator {
    pub fn new(src: &SceneSource) -> Locator {
        Locator::for_text(&src.path, &src.text)
    }
    pub fn for_text(path: &Path, text: &str) -> Locator {
        Locator {
            file: path.to_path_buf(),
            root: std::sync::OnceLock::new(),
            text: text.to_string(),
        }
    }
    fn root(&self) -> Option<&ron_cst::Node> {
        self.root
            .get_or_init(|| ron_cst::parse(&self.text).ok())
            .as_ref()
    }
    /// An issue at `path` (dotted, e.g. `bodies[0].source.radius`); the
    /// position is that of the deepest existing node along the path.
    pub fn issue(&self, path: &str, message: impl Into<String>) -> SceneIssue {
        let at = self.position(path);
        SceneIssue {
            file: self.file.clone(),
            at,
            field: Some(path.to_string()),
            message: message.into(),
        }
    }
    /// Position of the node at exactly `path`, if the text has it.
    pub fn position_exact(&self, path: &str) -> Option<(usize, usize)> {
        let root = self.root()?;
        let segs = ron_cst::parse_path(path).ok()?;
        let node = root.find(&segs)?;
        let lc = ron_cst::line_col(&self.text, node.span.start);
        Some((lc.line, lc.col))
    }
    fn position(&self, path: &str) -> Option<(usize, usize)> {
        let root = self.root()?;
        let mut segs = ron_cst::parse_path(path).ok()?;
        while !segs.is_empty() {
            if let Some(node) = root.find(&segs) {
                let lc = ron_cst::line_col(&self.text, node.span.start);
                return Some((lc.line, lc.col));
            }
            segs.pop();
        }
        None
    }
}
