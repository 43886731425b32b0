//! Parsers of the ICP tongue source files (`models/tongue/source/`).
//!
//! The files are the published ANSYS/ArtiSynth data (see
//! `models/tongue/README.md`). They are read as bytes and decoded lossily:
//! the `.mac` files carry Latin-1 comments and CRLF line ends. Everything
//! after `!` on a line of a `.mac` file is a comment.
//!
//! | file | parsed into |
//! | --- | --- |
//! | `tongue.node` | [`Source::nodes`]: `id x y z` (m), ids 1, 2, … in order |
//! | `tongue.elem` | [`Source::hexes`]: 8 node ids, 5 ANSYS tags, element id 1, 2, … |
//! | `CreateMuscles.mac` | [`MuscleSource::name`] (`muscleName(i) = '…'`) and [`MuscleSource::elements`] (`ESEL,S/A,ELEM,,first[,last[,stride]]`, `ESEL,NONE`, then `CM,NAME,ELEM`) |
//! | `Fibers.mac` | [`MuscleSource::fibres`]: `FIBER(k,f,m) = node id`, checked against `NB_NODES_FIBER(f,m)` and `NB_FIBERS(m)` |
//! | `MuscleMaxForce.txt` | [`Source::pair_max_force`]: `NAME newtons` per muscle pair |
//! | `jawAttachments.txt`, `hyoidAttachments.txt` | [`Source::jaw`], [`Source::hyoid`]: 0-based node indices |
//! | `TongueMeshProblems.txt` | [`Source::voids`]: the 6 nodes (0-based) of each of the two voids |
//! | `upbend_final.txt` | kept as text, parsed by [`super::trajectory`] |

#![forbid(unsafe_code)]

use std::collections::BTreeSet;
use std::path::Path;

/// The files the converter reads, all in one directory.
pub const FILES: [&str; 9] = [
    "tongue.node",
    "tongue.elem",
    "CreateMuscles.mac",
    "Fibers.mac",
    "MuscleMaxForce.txt",
    "jawAttachments.txt",
    "hyoidAttachments.txt",
    "TongueMeshProblems.txt",
    "upbend_final.txt",
];

/// A node of a fibre polyline as `Fibers.mac` names it: an ANSYS node id
/// (1-based id of `tongue.node`, or 4037/4042 for the styloid points).
pub type AnsysNode = usize;

/// One muscle of `CreateMuscles.mac` with its fibres of `Fibers.mac`.
#[derive(Clone, Debug, PartialEq)]
pub struct MuscleSource {
    /// e.g. `GGP_L`
    pub name: String,
    /// 0-based element indices, ascending and distinct.
    pub elements: Vec<usize>,
    /// The fibre polylines (fascicles), each a list of ANSYS node ids.
    pub fibres: Vec<Vec<AnsysNode>>,
}

/// The parsed source files.
#[derive(Clone, Debug, PartialEq)]
pub struct Source {
    /// Rest positions of the 946 mesh nodes, m (index = id − 1).
    pub nodes: Vec<[f64; 3]>,
    /// The 740 hexahedra, 0-based node indices in the file's order.
    pub hexes: Vec<[usize; 8]>,
    /// The 21 muscles in `muscleName` order.
    pub muscles: Vec<MuscleSource>,
    /// Maximum force per muscle pair (or unpaired muscle), N, in file order.
    pub pair_max_force: Vec<(String, f64)>,
    /// 0-based node indices fixed to the mandible.
    pub jaw: Vec<usize>,
    /// 0-based node indices fixed to the hyoid bone.
    pub hyoid: Vec<usize>,
    /// The node lists (0-based, as written) of the voids left by the removed
    /// inverted elements.
    pub voids: Vec<Vec<usize>>,
    /// The text of `upbend_final.txt`.
    pub upbend: String,
}

impl Source {
    /// Reads and parses the files of [`FILES`] in `dir`.
    pub fn read(dir: &Path) -> Result<Source, String> {
        let read = |name: &str| -> Result<String, String> {
            let path = dir.join(name);
            let bytes =
                std::fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            Ok(String::from_utf8_lossy(&bytes).into_owned())
        };
        let nodes = parse_nodes(&read("tongue.node")?)?;
        let hexes = parse_hexes(&read("tongue.elem")?, nodes.len())?;
        let (names, sets) = parse_muscle_sets(&read("CreateMuscles.mac")?, hexes.len())?;
        let fibres = parse_fibres(&read("Fibers.mac")?)?;
        if fibres.len() != names.len() {
            return Err(format!(
                "Fibers.mac defines fibres for {} muscles, CreateMuscles.mac names {}",
                fibres.len(),
                names.len()
            ));
        }
        let muscles = names
            .into_iter()
            .zip(fibres)
            .map(|(name, fibres)| {
                let elements = sets
                    .iter()
                    .find(|(n, _)| *n == name)
                    .map(|(_, e)| e.clone())
                    .ok_or_else(|| format!("CreateMuscles.mac: no component `CM,{name},ELEM`"))?;
                Ok(MuscleSource {
                    name,
                    elements,
                    fibres,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        let pair_max_force = parse_max_forces(&read("MuscleMaxForce.txt")?)?;
        let jaw = parse_indices(
            &read("jawAttachments.txt")?,
            "jawAttachments.txt",
            nodes.len(),
        )?;
        let hyoid = parse_indices(
            &read("hyoidAttachments.txt")?,
            "hyoidAttachments.txt",
            nodes.len(),
        )?;
        let voids = parse_voids(&read("TongueMeshProblems.txt")?, nodes.len())?;
        let upbend = read("upbend_final.txt")?;
        Ok(Source {
            nodes,
            hexes,
            muscles,
            pair_max_force,
            jaw,
            hyoid,
            voids,
            upbend,
        })
    }

    /// The maximum force (N) of the pair that muscle `name` (e.g. `GH_L`)
    /// belongs to: the name up to its `_L`/`_R` suffix.
    pub fn pair_force(&self, name: &str) -> Option<f64> {
        let base = pair_name(name);
        self.pair_max_force
            .iter()
            .find(|(n, _)| n == base)
            .map(|&(_, f)| f)
    }
}

/// `GGP_L` → `GGP`; `SL` → `SL`.
pub fn pair_name(muscle: &str) -> &str {
    muscle
        .strip_suffix("_L")
        .or_else(|| muscle.strip_suffix("_R"))
        .unwrap_or(muscle)
}

/// True for a muscle of a left/right pair (name ends in `_L` or `_R`).
pub fn is_paired(muscle: &str) -> bool {
    pair_name(muscle) != muscle
}

fn number<T: std::str::FromStr>(token: &str, what: &str) -> Result<T, String> {
    token
        .trim()
        .parse()
        .map_err(|_| format!("{what}: cannot parse {:?} as a number", token.trim()))
}

/// `tongue.node`: `id x y z` per line, ids 1, 2, 3, … in order.
pub fn parse_nodes(text: &str) -> Result<Vec<[f64; 3]>, String> {
    let mut nodes = Vec::new();
    for (k, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let what = format!("tongue.node line {}", k + 1);
        let t: Vec<&str> = line.split_whitespace().collect();
        if t.len() != 4 {
            return Err(format!(
                "{what}: expected `id x y z`, got {} fields",
                t.len()
            ));
        }
        let id: usize = number(t[0], &what)?;
        if id != nodes.len() + 1 {
            return Err(format!(
                "{what}: node id {id}, expected {} (ids must be 1, 2, 3, …)",
                nodes.len() + 1
            ));
        }
        let p = [
            number(t[1], &what)?,
            number(t[2], &what)?,
            number(t[3], &what)?,
        ];
        if !p.iter().all(|v: &f64| v.is_finite()) {
            return Err(format!("{what}: coordinate is not finite"));
        }
        nodes.push(p);
    }
    Ok(nodes)
}

/// `tongue.elem`: 8 node ids, 5 ANSYS tags, the element id (1, 2, … in
/// order). Returns 0-based node indices.
pub fn parse_hexes(text: &str, n_nodes: usize) -> Result<Vec<[usize; 8]>, String> {
    let mut hexes = Vec::new();
    for (k, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let what = format!("tongue.elem line {}", k + 1);
        let t: Vec<&str> = line.split_whitespace().collect();
        if t.len() != 14 {
            return Err(format!(
                "{what}: expected 8 node ids, 5 tags and the element id, got {} fields",
                t.len()
            ));
        }
        let id: usize = number(t[13], &what)?;
        if id != hexes.len() + 1 {
            return Err(format!(
                "{what}: element id {id}, expected {}",
                hexes.len() + 1
            ));
        }
        let mut hex = [0; 8];
        for (slot, tok) in hex.iter_mut().zip(&t[..8]) {
            let node: usize = number(tok, &what)?;
            if node == 0 || node > n_nodes {
                return Err(format!(
                    "{what}: node id {node} is not in tongue.node (1..={n_nodes})"
                ));
            }
            *slot = node - 1;
        }
        hexes.push(hex);
    }
    Ok(hexes)
}

/// The text of a `.mac` line without its comment and surrounding blanks.
fn code(line: &str) -> &str {
    line.split('!').next().unwrap_or("").trim()
}

/// Named element components `CM,NAME,ELEM`: (name, 0-based element indices).
pub type ElementSets = Vec<(String, Vec<usize>)>;

/// `CreateMuscles.mac`: the muscle names in `muscleName` order and every
/// element component `CM,NAME,ELEM` with its 0-based element indices.
pub fn parse_muscle_sets(
    text: &str,
    n_elements: usize,
) -> Result<(Vec<String>, ElementSets), String> {
    let mut names: Vec<(usize, String)> = Vec::new();
    let mut sets = Vec::new();
    let mut selection = BTreeSet::new();
    for (k, line) in text.lines().enumerate() {
        let what = format!("CreateMuscles.mac line {}", k + 1);
        let line = code(line);
        if let Some(rest) = line.strip_prefix("muscleName(") {
            let (index, value) = rest
                .split_once(')')
                .ok_or_else(|| format!("{what}: missing `)`"))?;
            let index: usize = number(index, &what)?;
            let name = value
                .trim()
                .trim_start_matches('=')
                .trim()
                .trim_matches('\'')
                .trim()
                .to_string();
            if name.is_empty() {
                return Err(format!("{what}: empty muscle name"));
            }
            names.push((index, name));
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        match fields[0].to_ascii_uppercase().as_str() {
            "ESEL" => {
                let kind = fields
                    .get(1)
                    .map(|s| s.to_ascii_uppercase())
                    .unwrap_or_default();
                if kind == "NONE" {
                    selection.clear();
                    continue;
                }
                if !(kind == "S" || kind == "A")
                    || fields.get(2).map(|s| s.to_ascii_uppercase()) != Some("ELEM".into())
                {
                    return Err(format!(
                        "{what}: unsupported selection {line:?} (only ESEL,S/A,ELEM and ESEL,NONE)"
                    ));
                }
                let first: usize = number(fields.get(4).copied().unwrap_or(""), &what)?;
                let last: usize = match fields.get(5) {
                    Some(s) if !s.is_empty() => number(s, &what)?,
                    _ => first,
                };
                let stride: usize = match fields.get(6) {
                    Some(s) if !s.is_empty() => number(s, &what)?,
                    _ => 1,
                };
                if first == 0 || last < first || last > n_elements || stride == 0 {
                    return Err(format!("{what}: bad element range {first}..{last} step {stride} (elements 1..={n_elements})"));
                }
                if kind == "S" {
                    selection.clear();
                }
                selection.extend((first..=last).step_by(stride).map(|e| e - 1));
            }
            "CM" => {
                let name = fields.get(1).copied().unwrap_or("").to_string();
                if fields.get(2).map(|s| s.to_ascii_uppercase()) != Some("ELEM".into())
                    || name.is_empty()
                {
                    return Err(format!(
                        "{what}: unsupported component {line:?} (only CM,NAME,ELEM)"
                    ));
                }
                sets.push((name, selection.iter().copied().collect()));
            }
            _ => {}
        }
    }
    names.sort_by_key(|(i, _)| *i);
    if names.iter().enumerate().any(|(k, (i, _))| *i != k + 1) {
        return Err("CreateMuscles.mac: muscleName indices must be 1, 2, 3, …".into());
    }
    Ok((names.into_iter().map(|(_, n)| n).collect(), sets))
}

/// `NAME(i,j,…)=value` → (NAME, [i, j, …], value).
fn indexed_assignment(line: &str) -> Option<(&str, Vec<usize>, usize)> {
    let (name, rest) = line.split_once('(')?;
    let (indices, value) = rest.split_once(')')?;
    let value = value.trim().strip_prefix('=')?.trim().parse().ok()?;
    let indices = indices
        .split(',')
        .map(|s| s.trim().parse().ok())
        .collect::<Option<Vec<usize>>>()?;
    Some((name.trim(), indices, value))
}

/// `Fibers.mac`: per muscle (in `muscleName` order), its fibre polylines
/// of ANSYS node ids. Every `FIBER(k,f,m)` for k ≤ `NB_NODES_FIBER(f,m)`
/// and f ≤ `NB_FIBERS(m)` must be given, and no other.
pub fn parse_fibres(text: &str) -> Result<Vec<Vec<Vec<AnsysNode>>>, String> {
    use std::collections::BTreeMap;
    let mut node: BTreeMap<(usize, usize, usize), usize> = BTreeMap::new();
    let mut n_nodes: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    let mut n_fibres: BTreeMap<usize, usize> = BTreeMap::new();
    for (k, line) in text.lines().enumerate() {
        let what = format!("Fibers.mac line {}", k + 1);
        let line = code(line);
        let Some((name, idx, value)) = indexed_assignment(line) else {
            continue;
        };
        let duplicate = match (name, idx.as_slice()) {
            ("FIBER", &[k, f, m]) => node.insert((m, f, k), value).is_some(),
            ("NB_NODES_FIBER", &[f, m]) => n_nodes.insert((m, f), value).is_some(),
            ("NB_FIBERS", &[m]) => n_fibres.insert(m, value).is_some(),
            ("FIBER" | "NB_NODES_FIBER" | "NB_FIBERS", _) => {
                return Err(format!("{what}: wrong number of indices"))
            }
            _ => false,
        };
        if duplicate {
            return Err(format!("{what}: {name}{idx:?} is assigned twice"));
        }
    }
    let n_muscles = n_fibres.len();
    if n_fibres.keys().copied().ne(1..=n_muscles) {
        return Err("Fibers.mac: NB_FIBERS(m) must be given for m = 1, 2, 3, …".into());
    }
    let mut out = Vec::new();
    let mut used = 0;
    for (&m, &nf) in &n_fibres {
        let mut fibres = Vec::new();
        for f in 1..=nf {
            let nn = *n_nodes
                .get(&(m, f))
                .ok_or_else(|| format!("Fibers.mac: NB_NODES_FIBER({f},{m}) is missing"))?;
            if nn < 2 {
                return Err(format!(
                    "Fibers.mac: fibre {f} of muscle {m} has {nn} nodes (at least 2)"
                ));
            }
            let poly = (1..=nn)
                .map(|k| {
                    node.get(&(m, f, k))
                        .copied()
                        .ok_or_else(|| format!("Fibers.mac: FIBER({k},{f},{m}) is missing"))
                })
                .collect::<Result<Vec<_>, _>>()?;
            used += nn;
            fibres.push(poly);
        }
        out.push(fibres);
    }
    if used != node.len() {
        return Err(format!(
            "Fibers.mac: {} FIBER entries, but NB_NODES_FIBER/NB_FIBERS account for {used}",
            node.len()
        ));
    }
    Ok(out)
}

/// `MuscleMaxForce.txt`: `NAME newtons` pairs (whitespace separated).
pub fn parse_max_forces(text: &str) -> Result<Vec<(String, f64)>, String> {
    let t: Vec<&str> = text.split_whitespace().collect();
    if !t.len().is_multiple_of(2) {
        return Err("MuscleMaxForce.txt: expected `NAME force` pairs".into());
    }
    t.chunks(2)
        .map(|p| {
            let f: f64 = number(p[1], "MuscleMaxForce.txt")?;
            if !(f.is_finite() && f > 0.0) {
                return Err(format!(
                    "MuscleMaxForce.txt: force of {} must be positive, got {f}",
                    p[0]
                ));
            }
            Ok((p[0].to_string(), f))
        })
        .collect()
}

/// A whitespace-separated list of distinct 0-based node indices.
pub fn parse_indices(text: &str, file: &str, n_nodes: usize) -> Result<Vec<usize>, String> {
    let mut seen = BTreeSet::new();
    text.split_whitespace()
        .map(|tok| {
            let i: usize = number(tok, file)?;
            if i >= n_nodes {
                return Err(format!(
                    "{file}: node index {i} out of range (0..{n_nodes})"
                ));
            }
            if !seen.insert(i) {
                return Err(format!("{file}: node index {i} appears twice"));
            }
            Ok(i)
        })
        .collect()
}

/// `TongueMeshProblems.txt`: the lines of exactly six integers (the wedge
/// node lists, 0-based as written).
pub fn parse_voids(text: &str, n_nodes: usize) -> Result<Vec<Vec<usize>>, String> {
    let mut voids = Vec::new();
    for line in text.lines() {
        let t: Vec<&str> = line.split_whitespace().collect();
        if t.len() == 6 && t.iter().all(|s| s.parse::<usize>().is_ok()) {
            let v: Vec<usize> = t.iter().map(|s| s.parse().unwrap_or(usize::MAX)).collect();
            if let Some(&bad) = v.iter().find(|&&i| i >= n_nodes) {
                return Err(format!(
                    "TongueMeshProblems.txt: node index {bad} out of range"
                ));
            }
            voids.push(v);
        }
    }
    Ok(voids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selections_add_ranges_with_strides_and_reset() {
        let text = "ESEL,S,ELEM,,3\r\nESEL,A,ELEM,,5,9,2 ! comment\nCM,A_L,ELEM \nESEL,S,ELEM,,1,2\nCM,B,ELEM\nESEL,NONE\nCM,C,ELEM\n\
                    muscleName(2)= 'B'\nmuscleName(1) = 'A_L'\n";
        let (names, sets) = parse_muscle_sets(text, 10).unwrap();
        assert_eq!(names, ["A_L", "B"]);
        assert_eq!(sets[0], ("A_L".to_string(), vec![2, 4, 6, 8]));
        assert_eq!(sets[1], ("B".to_string(), vec![0, 1]));
        assert_eq!(sets[2], ("C".to_string(), vec![]));
        assert!(parse_muscle_sets("ESEL,U,ELEM,,1\n", 10).is_err());
        assert!(parse_muscle_sets("ESEL,S,ELEM,,11\n", 10).is_err());
    }

    #[test]
    fn fibre_arrays_must_be_complete() {
        let ok = "FIBER(1,1,1)=5\nFIBER(2,1,1)=6\nNB_NODES_FIBER(1,1)=2\nNB_FIBERS(1)=1\n";
        assert_eq!(parse_fibres(ok).unwrap(), vec![vec![vec![5, 6]]]);
        let missing = "FIBER(1,1,1)=5\nNB_NODES_FIBER(1,1)=2\nNB_FIBERS(1)=1\n";
        assert!(parse_fibres(missing).unwrap_err().contains("FIBER(2,1,1)"));
        let extra = format!("{ok}FIBER(3,1,1)=7\n");
        assert!(parse_fibres(&extra).is_err());
    }

    #[test]
    fn pair_names() {
        assert_eq!(pair_name("GGP_L"), "GGP");
        assert_eq!(pair_name("TRANS_R"), "TRANS");
        assert_eq!(pair_name("SL"), "SL");
        assert!(is_paired("GH_R") && !is_paired("SL"));
    }
}
