//! Which unit paths become windows (the nodes matching compares with music segments).
//!
//! * Every natural stretch of `len` units of one clip is a window.
//! * A unit that no natural window covers (its clip, or its part of the clip, is too short)
//!   starts composite windows: its natural continuation as far as the clip goes, then its
//!   cheapest transitions, same-style ones first, branching over the best [`BRANCHES`] at
//!   each transition, at most [`MAX_COMPOSITES`] per starting unit.
//!
//! Only units inside the unit graph's largest strongly connected component are used, so
//! every window can be entered and left.

/// Transitions tried at each step of a composite window.
pub const BRANCHES: usize = 2;
/// Composite windows started from one unit at most.
pub const MAX_COMPOSITES: usize = 4;

/// What enumeration needs to know of a unit edge.
#[derive(Debug, Clone, Copy)]
pub struct Link {
    pub to: usize,
    pub natural: bool,
    pub cost: f64,
}

/// Unit paths of `len` units. `links[u]` are unit `u`'s out-edges, `style[u]` its clip's
/// style, `usable[u]` whether it is in the component.
pub fn enumerate(
    links: &[Vec<Link>],
    style: &[Option<&str>],
    usable: &[bool],
    len: usize,
) -> Vec<Vec<usize>> {
    let n = links.len();
    if len == 0 {
        return Vec::new();
    }
    let natural_next = |u: usize| -> Option<usize> {
        links[u]
            .iter()
            .find(|l| l.natural && usable[l.to])
            .map(|l| l.to)
    };
    let mut out = Vec::new();
    let mut covered = vec![false; n];
    for u in (0..n).filter(|&u| usable[u]) {
        let mut path = vec![u];
        while path.len() < len {
            match natural_next(*path.last().expect("non-empty")) {
                Some(v) => path.push(v),
                None => break,
            }
        }
        if path.len() == len {
            for &v in &path {
                covered[v] = true;
            }
            out.push(path);
        }
    }
    for u in (0..n).filter(|&u| usable[u] && !covered[u]) {
        let mut found = Vec::new();
        extend(
            &mut vec![u],
            len,
            links,
            style,
            usable,
            &natural_next,
            &mut found,
        );
        out.extend(found);
    }
    out
}

fn extend(
    path: &mut Vec<usize>,
    len: usize,
    links: &[Vec<Link>],
    style: &[Option<&str>],
    usable: &[bool],
    natural_next: &dyn Fn(usize) -> Option<usize>,
    found: &mut Vec<Vec<usize>>,
) {
    if found.len() >= MAX_COMPOSITES {
        return;
    }
    if path.len() == len {
        found.push(path.clone());
        return;
    }
    let last = *path.last().expect("non-empty");
    if let Some(v) = natural_next(last) {
        path.push(v);
        extend(path, len, links, style, usable, natural_next, found);
        path.pop();
        return;
    }
    let own = style[path[0]];
    let mut options: Vec<&Link> = links[last]
        .iter()
        .filter(|l| !l.natural && usable[l.to])
        .collect();
    // Same style first, then the cheapest.
    options.sort_by(|a, b| {
        (style[a.to] != own)
            .cmp(&(style[b.to] != own))
            .then(a.cost.total_cmp(&b.cost))
            .then(a.to.cmp(&b.to))
    });
    for l in options.into_iter().take(BRANCHES) {
        path.push(l.to);
        extend(path, len, links, style, usable, natural_next, found);
        path.pop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn link(to: usize, natural: bool, cost: f64) -> Link {
        Link { to, natural, cost }
    }

    #[test]
    fn natural_stretches_and_composites_for_short_clips() {
        // Clip A: units 0→1→2→3 (natural). Clip B (short): unit 4 alone, with
        // transitions to 1 (cheap) and 2; from 3 a transition to 4.
        let links = vec![
            vec![link(1, true, 0.0)],
            vec![link(2, true, 0.0)],
            vec![link(3, true, 0.0)],
            vec![link(4, false, 0.1)],
            vec![link(2, false, 0.2), link(1, false, 0.05)],
        ];
        let style = vec![Some("a"), Some("a"), Some("a"), Some("a"), Some("b")];
        let usable = vec![true; 5];
        let w = enumerate(&links, &style, &usable, 2);
        // Natural: [0,1], [1,2], [2,3]; unit 3 is covered (by [2,3]); unit 4 is not.
        assert!(w.contains(&vec![0, 1]) && w.contains(&vec![1, 2]) && w.contains(&vec![2, 3]));
        assert!(w.contains(&vec![4, 1]) && w.contains(&vec![4, 2]));
        assert_eq!(w.len(), 5);
        // Length 3: unit 4 continues naturally after its transition.
        let w3 = enumerate(&links, &style, &usable, 3);
        assert!(w3.contains(&vec![4, 1, 2]) && w3.contains(&vec![4, 2, 3]));
        // Unusable units never appear.
        let mut usable = vec![true; 5];
        usable[2] = false;
        let w = enumerate(&links, &style, &usable, 2);
        assert!(w.iter().all(|p| !p.contains(&2)));
    }
}
