//! No source file of the workspace imports another that imports it back.
//!
//! For every crate root (`crates/*/src/lib.rs`, `main.rs`, `bin/*.rs`) the
//! test follows the `mod` declarations to the module tree (module path ->
//! file), reads every `use` and every path that starts with `crate::`,
//! `super::`, `self::`, a child module or an imported name, and resolves it
//! to the file that *defines* the item: a name a file only re-exports
//! (`pub use a::X`, or a private `use` its children see) is followed to
//! where it is defined, so a crate root that re-exports its children stays
//! a facade and not a hub. Each resolved path from file A to another file B
//! is an edge A -> B; the graph of each crate must have no cycle.
//!
//! `#[cfg(test)]` items (the `mod tests` blocks and their `use super::*`)
//! are left out: a test module may reach into anything of its parent.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Crates with a known import cycle, skipped until it is removed (each
/// with the cycle it has). Empty: every crate is checked.
const KNOWN_CYCLES: &[(&str, &str)] = &[];

// ---- tokens ---------------------------------------------------------------

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    /// `::`
    PathSep,
    Punct(char),
    /// A literal or lifetime: nothing a path can be made of.
    Other,
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    line: usize,
}

fn is_ident_start(c: char) -> bool {
    c == '_' || c.is_alphabetic()
}

fn is_ident_char(c: char) -> bool {
    c == '_' || c.is_alphanumeric()
}

/// Splits Rust source into identifiers, `::` and punctuation; comments,
/// strings and character literals are dropped.
fn lex(src: &str) -> Vec<Token> {
    let c: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0usize, 1usize);
    let at = |k: usize| c.get(k).copied().unwrap_or('\0');
    while i < c.len() {
        let ch = c[i];
        let start_line = line;
        let push = |tok: Tok, out: &mut Vec<Token>| {
            out.push(Token {
                tok,
                line: start_line,
            })
        };
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && at(i + 1) == '/' {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && at(i + 1) == '*' {
            let mut depth = 0usize;
            while i < c.len() {
                if c[i] == '/' && at(i + 1) == '*' {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && at(i + 1) == '/' {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    line += usize::from(c[i] == '\n');
                    i += 1;
                }
            }
        } else if let Some(end) = raw_string_end(&c, i) {
            line += c[i..end].iter().filter(|&&x| x == '\n').count();
            i = end;
            push(Tok::Other, &mut out);
        } else if ch == '"' || ((ch == 'b' || ch == 'c') && at(i + 1) == '"') {
            i += if ch == '"' { 1 } else { 2 };
            while i < c.len() && c[i] != '"' {
                if c[i] == '\\' {
                    i += 1;
                }
                line += usize::from(at(i) == '\n');
                i += 1;
            }
            i += 1;
            push(Tok::Other, &mut out);
        } else if ch == '\'' || (ch == 'b' && at(i + 1) == '\'') {
            let q = if ch == '\'' { i } else { i + 1 };
            if at(q + 1) == '\\' {
                // An escaped character literal: past the escaped character,
                // up to the closing quote.
                i = q + 3;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
            } else if at(q + 2) == '\'' {
                i = q + 3;
            } else {
                // A lifetime or label.
                i = q + 1;
                while i < c.len() && is_ident_char(c[i]) {
                    i += 1;
                }
            }
            push(Tok::Other, &mut out);
        } else if ch == 'r' && at(i + 1) == '#' && is_ident_start(at(i + 2)) {
            let s = i + 2;
            i = s;
            while i < c.len() && is_ident_char(c[i]) {
                i += 1;
            }
            push(Tok::Ident(c[s..i].iter().collect()), &mut out);
        } else if is_ident_start(ch) {
            let s = i;
            while i < c.len() && is_ident_char(c[i]) {
                i += 1;
            }
            push(Tok::Ident(c[s..i].iter().collect()), &mut out);
        } else if ch == '$' && c[i + 1..].starts_with(&['c', 'r', 'a', 't', 'e']) {
            i += 6;
            push(Tok::Ident("$crate".into()), &mut out);
        } else if ch.is_ascii_digit() {
            while i < c.len()
                && (is_ident_char(c[i]) || (c[i] == '.' && at(i + 1).is_ascii_digit()))
            {
                i += 1;
            }
            push(Tok::Other, &mut out);
        } else if ch == ':' && at(i + 1) == ':' {
            i += 2;
            push(Tok::PathSep, &mut out);
        } else {
            i += 1;
            push(Tok::Punct(ch), &mut out);
        }
    }
    out
}

/// The end of a raw (byte) string literal starting at `i`, if one does.
fn raw_string_end(c: &[char], i: usize) -> Option<usize> {
    let mut k = i;
    if matches!(c.get(k), Some('b' | 'c')) {
        k += 1;
    }
    if c.get(k) != Some(&'r') {
        return None;
    }
    k += 1;
    let hashes = c[k..].iter().take_while(|&&x| x == '#').count();
    k += hashes;
    if c.get(k) != Some(&'"') {
        return None;
    }
    k += 1;
    while k < c.len() {
        if c[k] == '"'
            && c[k + 1..]
                .iter()
                .take(hashes)
                .filter(|&&x| x == '#')
                .count()
                == hashes
        {
            return Some(k + 1 + hashes);
        }
        k += 1;
    }
    Some(c.len())
}

// ---- the module tree --------------------------------------------------------

/// A path as written, in the module it was written in.
#[derive(Debug, Clone)]
struct PathRef {
    module: usize,
    segments: Vec<String>,
    line: usize,
}

#[derive(Debug, Default)]
struct Module {
    file: usize,
    parent: Option<usize>,
    children: BTreeMap<String, usize>,
    /// Items defined at the top level of the module.
    defs: BTreeSet<String>,
    /// Names brought in by `use` at the top level: name -> path.
    imports: BTreeMap<String, Vec<String>>,
    /// Paths of the module's `use ...::*`.
    globs: Vec<Vec<String>>,
}

/// One crate root's modules and the paths its files name.
#[derive(Debug, Default)]
struct Tree {
    files: Vec<PathBuf>,
    modules: Vec<Module>,
    refs: Vec<PathRef>,
}

impl Tree {
    /// Reads the crate whose root file is `root`, following `mod x;`.
    fn read(root: &Path) -> Result<Tree, String> {
        let mut tree = Tree::default();
        let dir = root.parent().unwrap_or(Path::new("")).to_path_buf();
        tree.read_file(root, None, dir)?;
        Ok(tree)
    }

    /// Adds the module of `file` (a child of `parent`) whose `mod x;`
    /// children live in `dir`; returns its id.
    fn read_file(
        &mut self,
        file: &Path,
        parent: Option<usize>,
        dir: PathBuf,
    ) -> Result<usize, String> {
        let src = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
        self.files.push(file.to_path_buf());
        let id = self.new_module(self.files.len() - 1, parent);
        let toks = lex(&src);
        let mut i = 0;
        self.items(&toks, &mut i, id, &dir)?;
        if i < toks.len() {
            return Err(format!(
                "{}, line {}: a `}}` closes nothing",
                file.display(),
                toks[i].line
            ));
        }
        Ok(id)
    }

    fn new_module(&mut self, file: usize, parent: Option<usize>) -> usize {
        self.modules.push(Module {
            file,
            parent,
            ..Module::default()
        });
        self.modules.len() - 1
    }

    /// Reads the items of module `m` from `toks[*i]` up to the `}` that
    /// closes it (or the end of the file).
    fn items(&mut self, toks: &[Token], i: &mut usize, m: usize, dir: &Path) -> Result<(), String> {
        let mut depth = 0usize;
        let mut test_only = false;
        while *i < toks.len() {
            let t = &toks[*i].tok;
            if test_only && *t != Tok::Punct('#') {
                skip_item(toks, i);
                test_only = false;
                continue;
            }
            match t {
                Tok::Punct('#') => test_only |= attribute(toks, i),
                Tok::Punct('{') => {
                    depth += 1;
                    *i += 1;
                }
                Tok::Punct('}') => {
                    if depth == 0 {
                        return Ok(());
                    }
                    depth -= 1;
                    *i += 1;
                }
                Tok::Ident(k) if k == "pub" => {
                    *i += 1;
                    if tok(toks, *i) == Some(&Tok::Punct('(')) {
                        skip_group(toks, i);
                    }
                }
                Tok::Ident(k) if k == "use" => {
                    let line = toks[*i].line;
                    for (segments, name) in use_tree(toks, i) {
                        if depth == 0 {
                            let md = &mut self.modules[m];
                            match &name {
                                Imported::Name(n) if n != "_" => {
                                    md.imports.insert(n.clone(), segments.clone());
                                }
                                Imported::Glob => md.globs.push(segments.clone()),
                                Imported::Name(_) => {}
                            }
                        }
                        self.refs.push(PathRef {
                            module: m,
                            segments,
                            line,
                        });
                    }
                }
                Tok::Ident(k) if k == "mod" && depth == 0 => self.module(toks, i, m, dir)?,
                Tok::Ident(k) if depth == 0 && is_item_keyword(k) => {
                    if let Some(name) = item_name(toks, *i) {
                        self.modules[m].defs.insert(name);
                    }
                    *i += 1;
                }
                Tok::Ident(_) if starts_path(toks, *i) => {
                    let line = toks[*i].line;
                    let segments = path_at(toks, i);
                    self.refs.push(PathRef {
                        module: m,
                        segments,
                        line,
                    });
                }
                _ => *i += 1,
            }
        }
        Ok(())
    }

    /// `mod name;` (a file) or `mod name { ... }` (inline) at `toks[*i]`.
    fn module(
        &mut self,
        toks: &[Token],
        i: &mut usize,
        m: usize,
        dir: &Path,
    ) -> Result<(), String> {
        let Some(Tok::Ident(name)) = tok(toks, *i + 1).cloned() else {
            *i += 1;
            return Ok(());
        };
        self.modules[m].defs.insert(name.clone());
        *i += 2;
        match tok(toks, *i) {
            Some(Tok::Punct(';')) => {
                *i += 1;
                let flat = dir.join(format!("{name}.rs"));
                let (file, child_dir) = if flat.exists() {
                    (flat, dir.join(&name))
                } else {
                    (dir.join(&name).join("mod.rs"), dir.join(&name))
                };
                if !file.exists() {
                    return Err(format!(
                        "module {name} of {}: neither {name}.rs nor {name}/mod.rs in {}",
                        self.files[self.modules[m].file].display(),
                        dir.display()
                    ));
                }
                let child = self.read_file(&file, Some(m), child_dir)?;
                self.modules[m].children.insert(name, child);
            }
            Some(Tok::Punct('{')) => {
                *i += 1;
                let child = self.new_module(self.modules[m].file, Some(m));
                self.modules[m].children.insert(name.clone(), child);
                self.items(toks, i, child, &dir.join(&name))?;
                *i += 1;
            }
            _ => {}
        }
        Ok(())
    }

    /// The file defining what `segments` names from module `m`, `None` for
    /// another crate's item (or std's).
    fn resolve(&self, m: usize, segments: &[String], hops: usize) -> Option<usize> {
        if hops > 32 {
            return Some(self.modules[m].file);
        }
        let (first, rest) = segments.split_first()?;
        let mut cur = match first.as_str() {
            "crate" | "$crate" => 0,
            "self" => m,
            "super" => self.modules[m].parent?,
            name => {
                let md = &self.modules[m];
                if let Some(&c) = md.children.get(name) {
                    c
                } else if md.defs.contains(name) {
                    return Some(md.file);
                } else if let Some(p) = md.imports.get(name) {
                    let mut p = p.clone();
                    p.extend_from_slice(rest);
                    return self.resolve(m, &p, hops + 1);
                } else {
                    return None;
                }
            }
        };
        let mut rest = rest;
        while let Some((s, tail)) = rest.split_first() {
            let next = match s.as_str() {
                "super" => self.modules[cur].parent,
                "self" => Some(cur),
                name => self.modules[cur].children.get(name).copied(),
            };
            match next {
                Some(n) => {
                    cur = n;
                    rest = tail;
                }
                None => break,
            }
        }
        let md = &self.modules[cur];
        let Some(name) = rest.first() else {
            return Some(md.file);
        };
        if md.defs.contains(name) {
            return Some(md.file);
        }
        if let Some(p) = md.imports.get(name) {
            let mut p = p.clone();
            p.extend_from_slice(&rest[1..]);
            return self.resolve(cur, &p, hops + 1);
        }
        for g in &md.globs {
            let mut p = g.clone();
            p.extend_from_slice(rest);
            if let Some(f) = self.resolve(cur, &p, hops + 1) {
                return Some(f);
            }
        }
        // Not found: the file the path points into.
        Some(md.file)
    }

    /// File -> file edges, each with one path that makes it.
    fn edges(&self) -> BTreeMap<usize, BTreeMap<usize, String>> {
        let mut out: BTreeMap<usize, BTreeMap<usize, String>> = BTreeMap::new();
        for r in &self.refs {
            let from = self.modules[r.module].file;
            if let Some(to) = self.resolve(r.module, &r.segments, 0) {
                if to != from {
                    out.entry(from)
                        .or_default()
                        .entry(to)
                        .or_insert_with(|| format!("line {}: {}", r.line, r.segments.join("::")));
                }
            }
        }
        out
    }

    /// The import cycles, each as its files in order with the path of each
    /// edge; empty if the graph is acyclic.
    fn cycles(&self) -> Vec<String> {
        let edges = self.edges();
        let mut state = vec![0u8; self.files.len()];
        let mut stack = Vec::new();
        let mut found = Vec::new();
        for f in 0..self.files.len() {
            if state[f] == 0 {
                self.dfs(f, &edges, &mut state, &mut stack, &mut found);
            }
        }
        found
    }

    fn dfs(
        &self,
        f: usize,
        edges: &BTreeMap<usize, BTreeMap<usize, String>>,
        state: &mut [u8],
        stack: &mut Vec<usize>,
        found: &mut Vec<String>,
    ) {
        state[f] = 1;
        stack.push(f);
        for &g in edges.get(&f).map(|e| e.keys()).into_iter().flatten() {
            match state[g] {
                0 => self.dfs(g, edges, state, stack, found),
                1 => {
                    let pos = stack.iter().position(|&x| x == g).unwrap_or(0);
                    let mut text = String::new();
                    let cycle: Vec<usize> = stack[pos..].iter().copied().chain([g]).collect();
                    for w in cycle.windows(2) {
                        let _ = writeln!(
                            text,
                            "  {} -> {} ({})",
                            shown(&self.files[w[0]]),
                            shown(&self.files[w[1]]),
                            edges[&w[0]][&w[1]]
                        );
                    }
                    found.push(text);
                }
                _ => {}
            }
        }
        stack.pop();
        state[f] = 2;
    }
}

fn tok(toks: &[Token], i: usize) -> Option<&Tok> {
    toks.get(i).map(|t| &t.tok)
}

fn is_item_keyword(k: &str) -> bool {
    matches!(
        k,
        "fn" | "struct" | "enum" | "union" | "trait" | "type" | "const" | "static" | "macro_rules"
    )
}

/// The name an item keyword at `i` defines (`const fn f` defines `f`
/// through its `fn`).
fn item_name(toks: &[Token], i: usize) -> Option<String> {
    let mut k = i + 1;
    while matches!(tok(toks, k), Some(Tok::Ident(s)) if s == "mut")
        || tok(toks, k) == Some(&Tok::Punct('!'))
    {
        k += 1;
    }
    match tok(toks, k) {
        Some(Tok::Ident(s)) if !matches!(s.as_str(), "fn" | "unsafe" | "extern" | "async") => {
            Some(s.clone())
        }
        _ => None,
    }
}

/// Skips the attribute at `toks[*i]` (`#` or `#!`); true if it is
/// `#[cfg(test)]`.
fn attribute(toks: &[Token], i: &mut usize) -> bool {
    *i += 1;
    if tok(toks, *i) == Some(&Tok::Punct('!')) {
        *i += 1;
    }
    let start = *i;
    skip_group(toks, i);
    let inner: Vec<&Tok> = toks[start..*i].iter().map(|t| &t.tok).collect();
    let test = [
        Tok::Punct('['),
        Tok::Ident("cfg".into()),
        Tok::Punct('('),
        Tok::Ident("test".into()),
        Tok::Punct(')'),
        Tok::Punct(']'),
    ];
    inner.len() == test.len() && inner.iter().zip(&test).all(|(a, b)| *a == b)
}

/// Skips a bracketed group starting at `toks[*i]` (`(`, `[` or `{`).
fn skip_group(toks: &[Token], i: &mut usize) {
    let mut depth = 0isize;
    while *i < toks.len() {
        match toks[*i].tok {
            Tok::Punct('(' | '[' | '{') => depth += 1,
            Tok::Punct(')' | ']' | '}') => depth -= 1,
            _ => {}
        }
        *i += 1;
        if depth <= 0 {
            return;
        }
    }
}

/// Skips one item: up to a `;` outside brackets or the end of its body
/// (and never past the `}` of the block that holds it).
fn skip_item(toks: &[Token], i: &mut usize) {
    let mut depth = 0isize;
    while *i < toks.len() {
        match toks[*i].tok {
            Tok::Punct('(' | '[' | '{') => depth += 1,
            Tok::Punct(')' | ']') => depth -= 1,
            Tok::Punct('}') => {
                if depth == 0 {
                    return;
                }
                depth -= 1;
                if depth == 0 {
                    *i += 1;
                    return;
                }
            }
            Tok::Punct(';') if depth == 0 => {
                *i += 1;
                return;
            }
            _ => {}
        }
        *i += 1;
    }
}

/// An identifier that begins a path: followed by `::`, not preceded by one.
fn starts_path(toks: &[Token], i: usize) -> bool {
    tok(toks, i + 1) == Some(&Tok::PathSep) && (i == 0 || tok(toks, i - 1) != Some(&Tok::PathSep))
}

/// The identifiers of the path at `toks[*i]`, advancing past them.
fn path_at(toks: &[Token], i: &mut usize) -> Vec<String> {
    let mut segments = Vec::new();
    while let Some(Tok::Ident(s)) = tok(toks, *i) {
        segments.push(s.clone());
        *i += 1;
        if tok(toks, *i) == Some(&Tok::PathSep) && matches!(tok(toks, *i + 1), Some(Tok::Ident(_)))
        {
            *i += 1;
        } else {
            break;
        }
    }
    segments
}

/// What one leaf of a `use` tree brings in.
#[derive(Debug, Clone, PartialEq)]
enum Imported {
    Name(String),
    Glob,
}

/// The leaves of the `use` declaration at `toks[*i]`, advancing past its `;`.
fn use_tree(toks: &[Token], i: &mut usize) -> Vec<(Vec<String>, Imported)> {
    *i += 1;
    if tok(toks, *i) == Some(&Tok::PathSep) {
        *i += 1;
    }
    let mut out = Vec::new();
    use_subtree(toks, i, Vec::new(), &mut out);
    while *i < toks.len() && toks[*i].tok != Tok::Punct(';') {
        *i += 1;
    }
    *i += 1;
    out
}

fn use_subtree(
    toks: &[Token],
    i: &mut usize,
    mut segments: Vec<String>,
    out: &mut Vec<(Vec<String>, Imported)>,
) {
    loop {
        match tok(toks, *i) {
            Some(Tok::Ident(s)) => {
                segments.push(s.clone());
                *i += 1;
                if tok(toks, *i) == Some(&Tok::PathSep) {
                    *i += 1;
                } else {
                    break;
                }
            }
            Some(Tok::Punct('{')) => {
                *i += 1;
                while *i < toks.len() && toks[*i].tok != Tok::Punct('}') {
                    use_subtree(toks, i, segments.clone(), out);
                    if tok(toks, *i) == Some(&Tok::Punct(',')) {
                        *i += 1;
                    }
                }
                *i += 1;
                return;
            }
            Some(Tok::Punct('*')) => {
                *i += 1;
                out.push((segments, Imported::Glob));
                return;
            }
            _ => return,
        }
    }
    if segments.last().is_some_and(|s| s == "self") {
        segments.pop();
    }
    let mut name = segments.last().cloned().unwrap_or_default();
    if matches!(tok(toks, *i), Some(Tok::Ident(s)) if s == "as") {
        if let Some(Tok::Ident(alias)) = tok(toks, *i + 1) {
            name = alias.clone();
        }
        *i += 2;
    }
    out.push((segments, Imported::Name(name)));
}

// ---- the check --------------------------------------------------------------

/// The crate roots of the crate in `dir`.
fn roots(dir: &Path) -> Vec<PathBuf> {
    let src = dir.join("src");
    let mut out: Vec<PathBuf> = ["lib.rs", "main.rs"]
        .iter()
        .map(|f| src.join(f))
        .filter(|p| p.exists())
        .collect();
    if let Ok(bins) = std::fs::read_dir(src.join("bin")) {
        let mut bins: Vec<PathBuf> = bins.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        bins.sort();
        for b in bins {
            if b.extension().is_some_and(|e| e == "rs") {
                out.push(b);
            } else if b.join("main.rs").exists() {
                out.push(b.join("main.rs"));
            }
        }
    }
    out
}

/// The import cycles of every root of the crate in `dir`.
fn crate_cycles(dir: &Path) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    for root in roots(dir) {
        out.extend(Tree::read(&root)?.cycles());
    }
    Ok(out)
}

fn workspace() -> PathBuf {
    let lab = Path::new(env!("CARGO_MANIFEST_DIR"));
    lab.parent()
        .and_then(Path::parent)
        .unwrap_or(lab)
        .to_path_buf()
}

/// A path relative to the workspace, as the failure message shows it.
fn shown(path: &Path) -> String {
    let ws = workspace();
    path.strip_prefix(&ws).unwrap_or(path).display().to_string()
}

#[test]
fn no_file_imports_one_that_imports_it_back() {
    let mut crates: Vec<PathBuf> = std::fs::read_dir(workspace().join("crates"))
        .expect("the workspace's crates folder")
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.join("src").is_dir())
        .collect();
    crates.sort();
    assert!(
        crates.len() > 1,
        "no crates found in {}",
        workspace().display()
    );
    let mut failures = String::new();
    let mut checked = 0;
    for dir in &crates {
        let name = dir
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .into_owned();
        let cycles = crate_cycles(dir).unwrap_or_else(|e| panic!("{e}"));
        let known = KNOWN_CYCLES.iter().any(|(n, _)| *n == name);
        match (cycles.is_empty(), known) {
            (true, false) => checked += 1,
            (false, true) => {}
            (true, true) => {
                let _ = writeln!(
                    failures,
                    "{name} no longer has an import cycle: remove it from KNOWN_CYCLES"
                );
            }
            (false, false) => {
                let _ = writeln!(failures, "{name} has import cycles:");
                for c in cycles {
                    let _ = writeln!(failures, "{c}");
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures}");
    assert!(checked > 0);
}

// ---- the checker's own cases ------------------------------------------------

/// A crate made of `files` (path under `src`, text) in a fresh folder.
fn fixture(files: &[(&str, &str)]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for (path, text) in files {
        let p = dir.path().join("src").join(path);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, text).unwrap();
    }
    dir
}

#[test]
fn a_root_that_defines_what_a_child_uses_and_imports_the_child_is_a_cycle() {
    let dir = fixture(&[
        ("lib.rs", "mod a;\npub use a::A;\npub enum Error { X }\n"),
        ("a.rs", "use crate::Error;\npub struct A(Error);\n"),
    ]);
    let cycles = crate_cycles(dir.path()).unwrap();
    assert_eq!(cycles.len(), 1, "{cycles:?}");
    assert!(cycles[0].contains("line 2: a::A"), "{}", cycles[0]);
    assert!(cycles[0].contains("line 1: crate::Error"), "{}", cycles[0]);
}

#[test]
fn a_parent_item_named_by_a_child_in_a_path_is_a_cycle() {
    let dir = fixture(&[
        ("lib.rs", "pub mod exp;\n"),
        (
            "exp.rs",
            "mod plan;\npub use plan::plan;\npub const JOURNAL: &str = \"j\";\n",
        ),
        (
            "exp/plan.rs",
            "pub fn plan() -> &'static str { super::JOURNAL }\n",
        ),
    ]);
    let cycles = crate_cycles(dir.path()).unwrap();
    assert_eq!(cycles.len(), 1, "{cycles:?}");
    assert!(cycles[0].contains("super::JOURNAL"), "{}", cycles[0]);
}

#[test]
fn re_exports_tests_comments_and_strings_make_no_cycle() {
    let dir = fixture(&[
        (
            "lib.rs",
            "mod error;\nmod a;\npub use a::A;\npub use error::Error;\n\
             // use a::A; crate::a::A\n/* crate::a::A */\n",
        ),
        ("error.rs", "pub enum Error { X }\n"),
        (
            "a/mod.rs",
            "use crate::Error;\nmod b;\npub use b::B;\npub struct A(Error);\n\
             const S: &str = \"super::B crate::A\";\n\
             #[cfg(test)]\nmod tests {\n    use super::*;\n    use crate::A;\n}\n",
        ),
        (
            "a/b.rs",
            "pub struct B(crate::error::Error, char, &'static str);\nconst C: char = '{';\n",
        ),
    ]);
    let cycles = crate_cycles(dir.path()).unwrap();
    assert!(cycles.is_empty(), "{cycles:?}");
    let tree = Tree::read(&dir.path().join("src/lib.rs")).unwrap();
    // The facade's re-exports point at the defining files only.
    let edges = tree.edges();
    let names = |f: usize| -> Vec<String> {
        edges
            .get(&f)
            .map(|e| {
                e.keys()
                    .map(|&t| {
                        tree.files[t]
                            .file_name()
                            .unwrap()
                            .to_string_lossy()
                            .into_owned()
                    })
                    .collect()
            })
            .unwrap_or_default()
    };
    assert_eq!(names(0), ["error.rs", "mod.rs"]);
    assert_eq!(names(2), ["error.rs", "b.rs"]);
    assert_eq!(names(3), ["error.rs"]);
}
