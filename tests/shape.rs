//! The workspace's shape rules, checked for every member crate: no import circle between modules, no long file, no long function.
//!
//! Run one crate with `cargo test --release --test shape -- <crate>` (package or folder name;
//! several names check several crates, none checks all). The members are read from the root
//! `Cargo.toml`, so a new crate is covered the day it joins the workspace.
//!
//! The rules, per crate:
//! - **No import circle** between sibling modules at any depth: module `a` naming `b`
//!   (`crate::b…`, `super::b…`, in code, `use` trees and macro bodies) while `b` names `a`,
//!   directly or through others. Code under `#[cfg(test)]` and `#[test]` does not count;
//!   comments never do (the paths are read from the parsed syntax, not from the text).
//!   Naming an ancestor (`super::Item` from a child) is not an edge: a child lives inside it.
//! - **No source file over 800 lines**: every `.rs` file of the crate (`src/`, `tests/`,
//!   `benches/`, `examples/`), less the lines of the data tables allow-listed below.
//! - **No function over 150 lines** (`fn` to closing brace): every function and method in `src/`
//!   and `examples/`, but `#[test]` functions, `#[cfg(test)]` modules and files, `tests/`,
//!   `benches/` and the data tables allow-listed below.
//!
//! Own `main` (`harness = false`): one check per member, every violation with `file:line` and
//! length. `SHAPE_FIGURES=1` also prints each crate's figures and module graph.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use proc_macro2::{TokenStream, TokenTree};
use syn::spanned::Spanned;
use syn::visit::Visit;

/// Parent module path -> child module -> the siblings it names.
type ModuleGraph = BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>>;

const MAX_FILE_LINES: usize = 800;
const MAX_FUNCTION_LINES: usize = 150;

/// Items that are data, not logic: (crate folder, file under it, item name). Their lines are left
/// out of the file's count and, were they functions, from the function rule. Each says why.
const DATA_TABLES: &[(&str, &str, &str)] = &[
    // The VHDL-2008 and Verilog-2005/SystemVerilog reserved words, one a line: a list to look
    // names up in, which no split would make easier to read.
    ("hdl-gen", "src/names.rs", "RESERVED"),
];

fn main() {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut failed = Vec::new();
    let mut checked = 0;
    for (dir, name) in members(root) {
        let folder = folder_key(root, &dir);
        if !filters.is_empty()
            && !filters
                .iter()
                .any(|f| name.contains(f.as_str()) || folder.contains(f.as_str()))
        {
            continue;
        }
        checked += 1;
        let shape = Shape::measure(&dir, &folder);
        if std::env::var_os("SHAPE_FIGURES").is_some() {
            println!("{}", shape.figures(&name));
            for (target, graph) in &shape.graphs {
                for (parent, children) in graph {
                    for (child, uses) in children.iter().filter(|(_, u)| !u.is_empty()) {
                        let names: Vec<&str> = uses.iter().map(String::as_str).collect();
                        println!(
                            "    {target} {}{child} -> {}",
                            parent.iter().map(|p| format!("{p}::")).collect::<String>(),
                            names.join(", ")
                        );
                    }
                }
            }
        }
        let violations = shape.violations();
        if violations.is_empty() {
            println!("shape of {name} ... ok");
        } else {
            println!(
                "shape of {name} ... FAILED ({} violations)",
                violations.len()
            );
            for v in &violations {
                println!("    {name}: {v}");
            }
            failed.push(name);
        }
    }
    if checked == 0 {
        println!("no workspace member matches {filters:?}");
        std::process::exit(1);
    }
    if !failed.is_empty() {
        println!("shape rules broken in: {}", failed.join(", "));
        std::process::exit(1);
    }
}

/// The crate's folder as the allow-list names it ("." for the root package).
fn folder_key(root: &Path, dir: &Path) -> String {
    match dir.strip_prefix(root) {
        Ok(rel) if rel.as_os_str().is_empty() => ".".into(),
        Ok(rel) => rel.to_string_lossy().replace('\\', "/"),
        Err(_) => dir.to_string_lossy().into_owned(),
    }
}

/// (folder, package name) of every workspace member, read from the root `Cargo.toml`.
fn members(root: &Path) -> Vec<(PathBuf, String)> {
    let manifest: toml::Table = read(&root.join("Cargo.toml"))
        .parse()
        .expect("root Cargo.toml");
    let list = manifest["workspace"]["members"]
        .as_array()
        .expect("workspace.members is a list");
    list.iter()
        .map(|m| {
            let dir = root.join(m.as_str().expect("a member is a path"));
            let own: toml::Table = read(&dir.join("Cargo.toml"))
                .parse()
                .expect("member Cargo.toml");
            let name = own["package"]["name"]
                .as_str()
                .expect("package.name")
                .to_string();
            (dir, name)
        })
        .collect()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// One crate's measured shape.
struct Shape {
    /// Every source file: path relative to the crate, lines counted, lines exempt as data.
    files: Vec<FileLines>,
    /// Every function the function rule applies to.
    functions: Vec<Function>,
    /// Per crate target (lib, bin): parent module path -> child -> siblings it names.
    graphs: Vec<(String, ModuleGraph)>,
    /// Lines of `src/`.
    src_lines: usize,
}

struct FileLines {
    path: String,
    lines: usize,
    data_lines: usize,
}

struct Function {
    file: String,
    line: usize,
    name: String,
    lines: usize,
}

/// A source file reached from a crate root through `mod` declarations.
struct ModuleFile {
    path: PathBuf,
    module: Vec<String>,
    test: bool,
}

impl Shape {
    fn measure(dir: &Path, key: &str) -> Shape {
        let mut all_files = Vec::new();
        for sub in ["src", "tests", "benches", "examples"] {
            rust_files(&dir.join(sub), &mut all_files);
        }
        all_files.sort();
        let rel = |p: &Path| {
            p.strip_prefix(dir)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/")
        };

        // Which files of src/ are test code, and the module graphs, from each crate root.
        let mut test_files = BTreeSet::new();
        let mut graphs = Vec::new();
        for root in crate_roots(dir) {
            let files = module_tree(&root);
            let modules: BTreeSet<Vec<String>> = files.iter().map(|f| f.module.clone()).collect();
            let mut references = Vec::new();
            let mut known = modules.clone();
            for f in &files {
                if f.test {
                    test_files.insert(f.path.clone());
                    continue;
                }
                let ast = parse(&f.path);
                let mut v = PathCollector {
                    module: f.module.clone(),
                    refs: &mut references,
                    inline_modules: &mut known,
                };
                v.visit_file(&ast);
            }
            graphs.push((rel(&root), sibling_graph(&known, &references)));
        }

        let mut files = Vec::new();
        let mut functions = Vec::new();
        let mut src_lines = 0;
        for p in &all_files {
            let path = rel(p);
            let text = read(p);
            let lines = text.lines().count();
            if path.starts_with("src/") {
                src_lines += lines;
            }
            let ast = parse(p);
            let tables: Vec<&str> = DATA_TABLES
                .iter()
                .filter(|(c, f, _)| *c == key && *f == path)
                .map(|(_, _, item)| *item)
                .collect();
            let data_lines = data_table_lines(&ast, &tables);
            files.push(FileLines {
                path: path.clone(),
                lines,
                data_lines,
            });
            let test_code = path.starts_with("tests/")
                || path.starts_with("benches/")
                || test_files.contains(p);
            if !test_code {
                let mut v = FunctionCollector {
                    file: &path,
                    tables: &tables,
                    out: &mut functions,
                };
                v.visit_file(&ast);
            }
        }
        Shape {
            files,
            functions,
            graphs,
            src_lines,
        }
    }

    fn violations(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (target, graph) in &self.graphs {
            for circle in circles(graph) {
                out.push(format!("{target}: import circle {circle}"));
            }
        }
        for f in &self.files {
            let counted = f.lines - f.data_lines;
            if counted > MAX_FILE_LINES {
                out.push(format!(
                    "{}: file of {counted} lines (over {MAX_FILE_LINES})",
                    f.path
                ));
            }
        }
        for f in &self.functions {
            if f.lines > MAX_FUNCTION_LINES {
                out.push(format!(
                    "{}:{}: fn {} of {} lines (over {MAX_FUNCTION_LINES})",
                    f.file, f.line, f.name, f.lines
                ));
            }
        }
        out
    }

    fn figures(&self, name: &str) -> String {
        let src: Vec<&FileLines> = self
            .files
            .iter()
            .filter(|f| f.path.starts_with("src/"))
            .collect();
        let longest_file = src.iter().max_by_key(|f| f.lines);
        let longest_fn = self
            .functions
            .iter()
            .filter(|f| f.file.starts_with("src/"))
            .max_by_key(|f| f.lines);
        let circles: Vec<String> = self
            .graphs
            .iter()
            .flat_map(|(t, g)| circles(g).into_iter().map(move |c| format!("{t}: {c}")))
            .collect();
        format!(
            "figures of {name}: src {} lines in {} files; longest file {}; longest fn {}; circles: {}",
            self.src_lines,
            src.len(),
            longest_file.map_or("-".into(), |f| format!("{} {}", f.path, f.lines)),
            longest_fn.map_or("-".into(), |f| format!("{} ({}:{}) {}", f.name, f.file, f.line, f.lines)),
            if circles.is_empty() { "none".into() } else { circles.join("; ") }
        )
    }
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn parse(p: &Path) -> syn::File {
    syn::parse_file(&read(p)).unwrap_or_else(|e| {
        let at = e.span().start();
        panic!("{}:{}:{}: {e}", p.display(), at.line, at.column + 1)
    })
}

/// `src/lib.rs`, `src/main.rs` and `src/bin/*.rs`: each the root of one module tree.
fn crate_roots(dir: &Path) -> Vec<PathBuf> {
    let src = dir.join("src");
    let mut roots: Vec<PathBuf> = ["lib.rs", "main.rs"]
        .iter()
        .map(|f| src.join(f))
        .filter(|p| p.is_file())
        .collect();
    let mut bins = Vec::new();
    if let Ok(entries) = std::fs::read_dir(src.join("bin")) {
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "rs") {
                bins.push(p);
            } else if p.join("main.rs").is_file() {
                bins.push(p.join("main.rs"));
            }
        }
    }
    bins.sort();
    roots.extend(bins);
    roots
}

fn is_test_attr(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        if a.path().is_ident("test") {
            return true;
        }
        // `cfg(test)`, and `cfg(all(test, ...))`: code that exists only in the test build.
        match &a.meta {
            syn::Meta::List(l) if l.path.is_ident("cfg") => {
                let text = l.tokens.to_string().replace(' ', "");
                text == "test" || text.starts_with("all(test,")
            }
            _ => false,
        }
    })
}

/// The visitor methods that leave out `#[cfg(test)]` and `#[test]` items, for both collectors.
macro_rules! skip_test_code {
    () => {
        fn visit_item(&mut self, i: &'ast syn::Item) {
            if !is_test_attr(item_attrs(i)) {
                syn::visit::visit_item(self, i);
            }
        }
        fn visit_impl_item(&mut self, i: &'ast syn::ImplItem) {
            if !is_test_attr(impl_item_attrs(i)) {
                syn::visit::visit_impl_item(self, i);
            }
        }
    };
}

/// An item's attributes (`#[cfg(test)]` and `#[test]` are what the rules look for).
fn item_attrs(i: &syn::Item) -> &[syn::Attribute] {
    use syn::Item as I;
    match i {
        I::Const(x) => &x.attrs,
        I::Enum(x) => &x.attrs,
        I::Fn(x) => &x.attrs,
        I::Impl(x) => &x.attrs,
        I::Macro(x) => &x.attrs,
        I::Mod(x) => &x.attrs,
        I::Static(x) => &x.attrs,
        I::Struct(x) => &x.attrs,
        I::Trait(x) => &x.attrs,
        I::Type(x) => &x.attrs,
        I::Use(x) => &x.attrs,
        _ => &[],
    }
}

fn impl_item_attrs(i: &syn::ImplItem) -> &[syn::Attribute] {
    match i {
        syn::ImplItem::Const(x) => &x.attrs,
        syn::ImplItem::Fn(x) => &x.attrs,
        syn::ImplItem::Type(x) => &x.attrs,
        syn::ImplItem::Macro(x) => &x.attrs,
        _ => &[],
    }
}

/// Follows `mod name;` from a crate root to every file of the module tree.
fn module_tree(root: &Path) -> Vec<ModuleFile> {
    let mut out = Vec::new();
    let mut queue = vec![ModuleFile {
        path: root.to_path_buf(),
        module: Vec::new(),
        test: false,
    }];
    while let Some(file) = queue.pop() {
        let ast = parse(&file.path);
        // Children of lib.rs, main.rs and mod.rs live beside them; of a.rs, in a/.
        let stem = file
            .path
            .file_stem()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let here = file.path.parent().unwrap().to_path_buf();
        let child_dir = if file.module.is_empty() || stem == "mod" {
            here.clone()
        } else {
            here.join(&stem)
        };
        collect_mod_decls(
            &ast.items,
            &child_dir,
            &here,
            &file.module,
            file.test,
            &mut queue,
        );
        out.push(file);
    }
    out
}

fn collect_mod_decls(
    items: &[syn::Item],
    child_dir: &Path,
    file_dir: &Path,
    module: &[String],
    test: bool,
    queue: &mut Vec<ModuleFile>,
) {
    for item in items {
        let syn::Item::Mod(m) = item else { continue };
        let name = m.ident.to_string();
        let test = test || is_test_attr(&m.attrs);
        let mut path = module.to_vec();
        path.push(name.clone());
        if let Some((_, inner)) = &m.content {
            collect_mod_decls(inner, &child_dir.join(&name), file_dir, &path, test, queue);
            continue;
        }
        let explicit = m.attrs.iter().find_map(|a| match &a.meta {
            syn::Meta::NameValue(nv) if nv.path.is_ident("path") => match &nv.value {
                syn::Expr::Lit(syn::ExprLit {
                    lit: syn::Lit::Str(s),
                    ..
                }) => Some(s.value()),
                _ => None,
            },
            _ => None,
        });
        let file = match explicit {
            Some(p) => file_dir.join(p),
            None => {
                let flat = child_dir.join(format!("{name}.rs"));
                if flat.is_file() {
                    flat
                } else {
                    child_dir.join(&name).join("mod.rs")
                }
            }
        };
        assert!(
            file.is_file(),
            "mod {name} declared but {} is missing",
            file.display()
        );
        queue.push(ModuleFile {
            path: file,
            module: path,
            test,
        });
    }
}

/// Collects, from non-test code, the module paths every `crate::`/`super::`/`self::` path names.
struct PathCollector<'a> {
    module: Vec<String>,
    /// (the module the code is in, the path it names, resolved from the crate root)
    refs: &'a mut Vec<(Vec<String>, Vec<String>)>,
    inline_modules: &'a mut BTreeSet<Vec<String>>,
}

impl PathCollector<'_> {
    fn record(&mut self, segments: &[String]) {
        let Some(first) = segments.first() else {
            return;
        };
        let mut base: Vec<String> = match first.as_str() {
            "crate" => Vec::new(),
            "super" | "self" => self.module.clone(),
            _ => return,
        };
        let mut rest = &segments[1..];
        if first == "super" {
            base.pop();
        }
        while rest.first().is_some_and(|s| s == "super") {
            base.pop();
            rest = &rest[1..];
        }
        base.extend(rest.iter().cloned());
        self.refs.push((self.module.clone(), base));
    }

    fn use_tree(&mut self, prefix: &mut Vec<String>, tree: &syn::UseTree) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                self.use_tree(prefix, &p.tree);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                prefix.push(n.ident.to_string());
                self.record(&prefix.clone());
                prefix.pop();
            }
            syn::UseTree::Rename(r) => {
                prefix.push(r.ident.to_string());
                self.record(&prefix.clone());
                prefix.pop();
            }
            syn::UseTree::Glob(_) => self.record(&prefix.clone()),
            syn::UseTree::Group(g) => {
                for t in &g.items {
                    self.use_tree(prefix, t);
                }
            }
        }
    }

    /// Paths inside macro bodies (`format!("{}", crate::x::y())`) are tokens, not syntax.
    fn tokens(&mut self, tokens: TokenStream) {
        let trees: Vec<TokenTree> = tokens.into_iter().collect();
        let mut i = 0;
        while i < trees.len() {
            if let TokenTree::Group(g) = &trees[i] {
                self.tokens(g.stream());
                i += 1;
                continue;
            }
            let starts =
                matches!(&trees[i], TokenTree::Ident(id) if id == "crate" || id == "super");
            let preceded_by_colons =
                i > 0 && matches!(&trees[i - 1], TokenTree::Punct(p) if p.as_char() == ':');
            if !starts || preceded_by_colons {
                i += 1;
                continue;
            }
            let mut segments = vec![trees[i].to_string()];
            let mut j = i + 1;
            while j + 2 < trees.len()
                && matches!(&trees[j], TokenTree::Punct(p) if p.as_char() == ':')
                && matches!(&trees[j + 1], TokenTree::Punct(p) if p.as_char() == ':')
            {
                match &trees[j + 2] {
                    TokenTree::Ident(id) => segments.push(id.to_string()),
                    _ => break,
                }
                j += 3;
            }
            if segments.len() > 1 {
                self.record(&segments);
            }
            i = j;
        }
    }
}

impl<'ast> Visit<'ast> for PathCollector<'_> {
    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        if let Some((_, items)) = &m.content {
            self.module.push(m.ident.to_string());
            self.inline_modules.insert(self.module.clone());
            for item in items {
                self.visit_item(item);
            }
            self.module.pop();
        }
    }
    skip_test_code!();
    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        self.use_tree(&mut Vec::new(), &u.tree);
    }
    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segments: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        self.record(&segments);
        syn::visit::visit_path(self, p);
    }
    fn visit_macro(&mut self, m: &'ast syn::Macro) {
        self.visit_path(&m.path);
        self.tokens(m.tokens.clone());
    }
}

/// Parent module -> child -> the siblings that child (or anything inside it) names.
fn sibling_graph(
    modules: &BTreeSet<Vec<String>>,
    references: &[(Vec<String>, Vec<String>)],
) -> BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> {
    let mut graph: BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for m in modules.iter().filter(|m| !m.is_empty()) {
        let (name, parent) = m.split_last().unwrap();
        graph
            .entry(parent.to_vec())
            .or_default()
            .entry(name.clone())
            .or_default();
    }
    for (from, to) in references {
        // The module the path names: its longest prefix that is a module.
        let target = (0..=to.len())
            .rev()
            .map(|n| &to[..n])
            .find(|p| modules.contains(*p))
            .unwrap_or(&[]);
        let common = from.iter().zip(target).take_while(|(a, b)| a == b).count();
        if common < from.len() && common < target.len() {
            graph
                .entry(from[..common].to_vec())
                .or_default()
                .entry(from[common].clone())
                .or_default()
                .insert(target[common].clone());
        }
    }
    graph
}

/// Every circle, one per strongly connected group of siblings, as `parent::a -> b -> a`, naming
/// the whole group where it is larger than the shortest circle shown.
fn circles(graph: &BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>>) -> Vec<String> {
    let mut out = Vec::new();
    for (parent, children) in graph {
        let prefix = if parent.is_empty() {
            String::new()
        } else {
            format!("{}::", parent.join("::"))
        };
        let mut reported: BTreeSet<String> = BTreeSet::new();
        for start in children.keys() {
            if reported.contains(start) {
                continue;
            }
            // The members of start's group: reachable from start and reaching back to it.
            let from = reach(children, start);
            let group: BTreeSet<String> = from
                .iter()
                .filter(|n| reach(children, n).contains(start))
                .cloned()
                .collect();
            if group.len() < 2 && !children[start].contains(start) {
                continue;
            }
            let path = shortest_cycle(children, start, &group);
            let mut text = format!("{prefix}{}", path.join(" -> "));
            if group.len() + 1 > path.len() {
                let all: Vec<&str> = group.iter().map(String::as_str).collect();
                text += &format!(" (one of the circles among {})", all.join(", "));
            }
            out.push(text);
            reported.extend(group);
        }
    }
    out
}

fn reach(g: &BTreeMap<String, BTreeSet<String>>, start: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut stack = vec![start.to_string()];
    while let Some(n) = stack.pop() {
        for d in g.get(&n).into_iter().flatten() {
            if seen.insert(d.clone()) {
                stack.push(d.clone());
            }
        }
    }
    seen
}

/// The shortest way round from start back to start, within its group (breadth first).
fn shortest_cycle(
    g: &BTreeMap<String, BTreeSet<String>>,
    start: &str,
    group: &BTreeSet<String>,
) -> Vec<String> {
    let mut back: BTreeMap<String, String> = BTreeMap::new();
    let mut queue = std::collections::VecDeque::from([start.to_string()]);
    while let Some(n) = queue.pop_front() {
        for d in g
            .get(&n)
            .into_iter()
            .flatten()
            .filter(|d| group.contains(*d))
        {
            if d == start {
                let mut path = vec![start.to_string()];
                let mut at = n.clone();
                while at != start {
                    path.push(at.clone());
                    at = back[&at].clone();
                }
                path.push(start.to_string());
                let last = path.len() - 1;
                path[1..last].reverse();
                return path;
            }
            if !back.contains_key(d) {
                back.insert(d.clone(), n.clone());
                queue.push_back(d.clone());
            }
        }
    }
    vec![start.to_string()]
}

/// Lines of the allow-listed data tables that are items of this file.
fn data_table_lines(ast: &syn::File, tables: &[&str]) -> usize {
    ast.items
        .iter()
        .filter_map(|item| {
            let (ident, span) = match item {
                syn::Item::Const(c) => (&c.ident, c.span()),
                syn::Item::Static(s) => (&s.ident, s.span()),
                syn::Item::Fn(f) => (&f.sig.ident, f.span()),
                _ => return None,
            };
            tables
                .contains(&ident.to_string().as_str())
                .then(|| span.end().line - span.start().line + 1)
        })
        .sum()
}

/// Collects every non-test function with its length, `fn` to closing brace.
struct FunctionCollector<'a> {
    file: &'a str,
    tables: &'a [&'a str],
    out: &'a mut Vec<Function>,
}

impl FunctionCollector<'_> {
    fn push(&mut self, sig: &syn::Signature, body: &syn::Block) {
        let name = sig.ident.to_string();
        if self.tables.contains(&name.as_str()) {
            return;
        }
        let start = sig.span().start().line;
        let end = body.brace_token.span.close().end().line;
        self.out.push(Function {
            file: self.file.to_string(),
            line: start,
            name,
            lines: end - start + 1,
        });
    }
}

impl<'ast> Visit<'ast> for FunctionCollector<'_> {
    skip_test_code!();
    fn visit_item_fn(&mut self, f: &'ast syn::ItemFn) {
        self.push(&f.sig, &f.block);
        syn::visit::visit_item_fn(self, f);
    }
    fn visit_impl_item_fn(&mut self, f: &'ast syn::ImplItemFn) {
        self.push(&f.sig, &f.block);
        syn::visit::visit_impl_item_fn(self, f);
    }
    fn visit_trait_item_fn(&mut self, f: &'ast syn::TraitItemFn) {
        if let Some(body) = &f.default {
            if !is_test_attr(&f.attrs) {
                self.push(&f.sig, body);
            }
        }
        syn::visit::visit_trait_item_fn(self, f);
    }
}
