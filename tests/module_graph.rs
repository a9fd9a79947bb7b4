//! The module graph has no cycle: no module uses another that uses it back,
//! directly or through others. A parent that registers its children (tests,
//! engines, effects) keeps what they share in a sibling file, so a child never
//! reaches up into the registry that names it.
//!
//! Each source file is a node. A file uses another when a path in it (a `use`
//! or an expression or type path starting at `crate`, `super`, `self` or one
//! of its own child modules) resolves into that file's module. Paths inside
//! macro calls are not seen.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use syn::visit::Visit;

type ModulePath = Vec<String>;

/// The files of one crate, found by following `mod NAME;` from its root.
fn crate_files(root: &Path) -> BTreeMap<ModulePath, syn::File> {
    let mut files = BTreeMap::new();
    let mut pending = vec![(Vec::new(), root.to_path_buf())];
    while let Some((module, file)) = pending.pop() {
        let text = std::fs::read_to_string(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        let parsed = syn::parse_file(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        // Children of `a/mod.rs`, `lib.rs` and `main.rs` live beside it; those of `a.rs` in `a/`.
        let stem = file.file_stem().unwrap().to_string_lossy().into_owned();
        let dir: PathBuf = if ["mod", "lib", "main"].contains(&stem.as_str()) {
            file.parent().unwrap().to_path_buf()
        } else {
            file.parent().unwrap().join(&stem)
        };
        for item in &parsed.items {
            if let syn::Item::Mod(m) = item {
                if m.content.is_none() {
                    let name = m.ident.to_string();
                    let flat = dir.join(format!("{name}.rs"));
                    let child = if flat.exists() { flat } else { dir.join(&name).join("mod.rs") };
                    let mut path = module.clone();
                    path.push(name);
                    pending.push((path, child));
                }
            }
        }
        files.insert(module, parsed);
    }
    files
}

/// Collects the absolute module paths a file's paths point into.
struct Uses<'a> {
    /// The module the visitor is in: the file's, plus any inline `mod` it entered.
    module: ModulePath,
    /// Child module names declared in each module visited.
    children: &'a BTreeMap<ModulePath, BTreeSet<String>>,
    found: BTreeSet<ModulePath>,
}

impl Uses<'_> {
    fn resolve(&mut self, segments: &[String]) {
        let Some(first) = segments.first() else { return };
        let mut base: ModulePath = match first.as_str() {
            "crate" => Vec::new(),
            "self" | "super" => self.module.clone(),
            name if self.children.get(&self.module).is_some_and(|c| c.contains(name)) => {
                let mut m = self.module.clone();
                m.push(name.to_string());
                m
            }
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
        self.found.insert(base);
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
                self.resolve(&prefix.clone());
                prefix.pop();
            }
            syn::UseTree::Rename(r) => {
                prefix.push(r.ident.to_string());
                self.resolve(&prefix.clone());
                prefix.pop();
            }
            syn::UseTree::Glob(_) => self.resolve(&prefix.clone()),
            syn::UseTree::Group(g) => {
                for t in &g.items {
                    self.use_tree(prefix, t);
                }
            }
        }
    }
}

impl<'ast> Visit<'ast> for Uses<'_> {
    fn visit_item_use(&mut self, u: &'ast syn::ItemUse) {
        self.use_tree(&mut Vec::new(), &u.tree);
    }

    fn visit_path(&mut self, p: &'ast syn::Path) {
        let segments: Vec<String> = p.segments.iter().map(|s| s.ident.to_string()).collect();
        self.resolve(&segments);
        syn::visit::visit_path(self, p);
    }

    /// `pub(crate)` and `pub(super)` say who may see an item, not what it uses.
    fn visit_vis_restricted(&mut self, _: &'ast syn::VisRestricted) {}

    fn visit_item_mod(&mut self, m: &'ast syn::ItemMod) {
        if m.content.is_some() {
            self.module.push(m.ident.to_string());
            syn::visit::visit_item_mod(self, m);
            self.module.pop();
        }
    }
}

/// Inline modules' child declarations too, so `tests::x` inside a file resolves.
fn declared_children(files: &BTreeMap<ModulePath, syn::File>) -> BTreeMap<ModulePath, BTreeSet<String>> {
    fn walk(module: &ModulePath, items: &[syn::Item], out: &mut BTreeMap<ModulePath, BTreeSet<String>>) {
        for item in items {
            if let syn::Item::Mod(m) = item {
                out.entry(module.clone()).or_default().insert(m.ident.to_string());
                if let Some((_, inner)) = &m.content {
                    let mut path = module.clone();
                    path.push(m.ident.to_string());
                    walk(&path, inner, out);
                }
            }
        }
    }
    let mut out = BTreeMap::new();
    for (module, file) in files {
        walk(module, &file.items, &mut out);
    }
    out
}

/// File → the files it uses.
fn file_graph(root: &Path) -> BTreeMap<ModulePath, BTreeSet<ModulePath>> {
    let files = crate_files(root);
    let children = declared_children(&files);
    let owning_file = |path: &ModulePath| -> ModulePath {
        (0..=path.len()).rev().map(|k| path[..k].to_vec()).find(|p| files.contains_key(p)).unwrap_or_default()
    };
    let mut graph = BTreeMap::new();
    for (module, file) in &files {
        let mut uses = Uses { module: module.clone(), children: &children, found: BTreeSet::new() };
        uses.visit_file(file);
        let targets: BTreeSet<ModulePath> = uses.found.iter().map(|p| owning_file(p)).filter(|t| t != module).collect();
        graph.insert(module.clone(), targets);
    }
    graph
}

fn name(m: &ModulePath) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

/// Every cycle's modules, one line per strongly connected group of files.
fn cycles(graph: &BTreeMap<ModulePath, BTreeSet<ModulePath>>) -> Vec<String> {
    let reaches = |from: &ModulePath| -> BTreeSet<ModulePath> {
        let mut seen = BTreeSet::new();
        let mut stack: Vec<ModulePath> = graph[from].iter().cloned().collect();
        while let Some(m) = stack.pop() {
            if seen.insert(m.clone()) {
                stack.extend(graph.get(&m).into_iter().flatten().cloned());
            }
        }
        seen
    };
    let reach: BTreeMap<&ModulePath, BTreeSet<ModulePath>> = graph.keys().map(|m| (m, reaches(m))).collect();
    let mut groups: BTreeSet<Vec<String>> = BTreeSet::new();
    for m in graph.keys() {
        if reach[m].contains(m) {
            let group: Vec<String> =
                graph.keys().filter(|o| reach[m].contains(*o) && reach[*o].contains(m)).map(name).collect();
            groups.insert(group);
        }
    }
    groups.into_iter().map(|g| g.join(" ↔ ")).collect()
}

fn assert_acyclic(root: &str) {
    let graph = file_graph(&Path::new(env!("CARGO_MANIFEST_DIR")).join(root));
    assert!(graph.len() > 3, "{root}: only {} modules found; the walk is broken", graph.len());
    let found = cycles(&graph);
    assert!(found.is_empty(), "{root}: modules that use each other:\n  {}", found.join("\n  "));
}

#[test]
fn the_library_modules_form_no_cycle() {
    assert_acyclic("src/lib.rs");
}

#[test]
fn the_command_line_modules_form_no_cycle() {
    assert_acyclic("src/main.rs");
}

#[test]
fn the_native_solver_modules_form_no_cycle() {
    assert_acyclic("native_dem/src/lib.rs");
}

#[test]
fn a_registry_and_a_child_that_reach_each_other_are_caught() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path();
    std::fs::create_dir_all(src.join("tests")).unwrap();
    std::fs::write(src.join("lib.rs"), "pub mod tests;\npub mod shared;\n").unwrap();
    std::fs::write(src.join("shared.rs"), "pub struct Scene;\n").unwrap();
    std::fs::write(src.join("tests/mod.rs"), "mod ut;\npub trait Test {}\npub fn create() { ut::create(); }\n")
        .unwrap();
    std::fs::write(src.join("tests/ut.rs"), "use super::Test;\nuse crate::shared::Scene;\npub fn create() {}\n")
        .unwrap();
    let found = cycles(&file_graph(&src.join("lib.rs")));
    assert_eq!(found, vec!["tests ↔ tests::ut".to_string()]);
    // With the trait in a sibling of the child, the cycle is gone.
    std::fs::write(src.join("tests/mod.rs"), "mod ut;\nmod interface;\npub fn create() { ut::create(); }\n").unwrap();
    std::fs::write(src.join("tests/interface.rs"), "pub trait Test {}\n").unwrap();
    std::fs::write(src.join("tests/ut.rs"), "use super::interface::Test;\npub fn create() {}\n").unwrap();
    assert!(cycles(&file_graph(&src.join("lib.rs"))).is_empty());
}
