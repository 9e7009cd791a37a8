//! `Accept` negotiation (RFC 9110 §12.5.1): media ranges with q-values; the most
//! specific range that matches a representation gives its quality.

/// One media range of an `Accept` header.
#[derive(Debug, Clone, PartialEq)]
struct Range {
    kind: String,
    subtype: String,
    q: f32,
}

fn parse(accept: &str) -> Vec<Range> {
    accept
        .split(',')
        .filter_map(|item| {
            let mut parts = item.split(';');
            let media = parts.next()?.trim().to_ascii_lowercase();
            let (kind, subtype) = media.split_once('/')?;
            let mut q = 1.0f32;
            for p in parts {
                if let Some((k, v)) = p.split_once('=') {
                    if k.trim().eq_ignore_ascii_case("q") {
                        // A malformed weight makes the range unusable, not "1".
                        q = v.trim().parse().ok().filter(|q| (0.0..=1.0).contains(q))?;
                    }
                }
            }
            Some(Range {
                kind: kind.trim().to_string(),
                subtype: subtype.trim().to_string(),
                q,
            })
        })
        .collect()
}

/// Quality of `media` (`type/subtype`, parameters ignored) under `ranges`: the most
/// specific matching range decides; no match is 0.
fn quality(ranges: &[Range], media: &str) -> f32 {
    let essence = media.split(';').next().unwrap_or("").trim();
    let (kind, subtype) = essence.split_once('/').unwrap_or((essence, ""));
    ranges
        .iter()
        .filter_map(|r| {
            let specificity = match (r.kind.as_str(), r.subtype.as_str()) {
                (k, s) if k.eq_ignore_ascii_case(kind) && s.eq_ignore_ascii_case(subtype) => 3,
                (k, "*") if k.eq_ignore_ascii_case(kind) => 2,
                ("*", "*") => 1,
                _ => return None,
            };
            Some((specificity, r.q))
        })
        .max_by_key(|(s, _)| *s)
        .map_or(0.0, |(_, q)| q)
}

/// The index of the best of `offered` media types under `accept` (no header:
/// the first). Ties go to the earlier offer; `None` when nothing is acceptable.
pub fn choose(accept: Option<&str>, offered: &[&str]) -> Option<usize> {
    let Some(accept) = accept.map(str::trim).filter(|a| !a.is_empty()) else {
        return (!offered.is_empty()).then_some(0);
    };
    let ranges = parse(accept);
    let mut best: Option<(usize, f32)> = None;
    for (i, media) in offered.iter().enumerate() {
        let q = quality(&ranges, media);
        if q > 0.0 && best.is_none_or(|(_, bq)| q > bq) {
            best = Some((i, q));
        }
    }
    best.map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    const OFFERED: [&str; 3] = [
        "text/plain; charset=utf-8",
        "application/json",
        "application/octet-stream",
    ];

    #[test]
    fn q_values_and_specificity_decide() {
        assert_eq!(choose(None, &OFFERED), Some(0));
        assert_eq!(choose(Some("*/*"), &OFFERED), Some(0));
        assert_eq!(choose(Some("application/json"), &OFFERED), Some(1));
        assert_eq!(
            choose(Some("text/plain;q=0.2, application/json;q=0.9"), &OFFERED),
            Some(1)
        );
        assert_eq!(
            choose(Some("application/json;q=0, */*;q=0.1"), &OFFERED),
            Some(0)
        );
        // The specific range beats the wildcard that would allow it.
        assert_eq!(
            choose(Some("text/plain;q=0, */*"), &OFFERED),
            Some(1),
            "text/plain refused explicitly"
        );
        assert_eq!(choose(Some("text/*"), &OFFERED), Some(0));
        assert_eq!(choose(Some("application/*"), &OFFERED), Some(1));
        assert_eq!(choose(Some("image/png"), &OFFERED), None);
        assert_eq!(choose(Some("*/*;q=0"), &OFFERED), None);
        assert_eq!(choose(Some("application/octet-stream"), &OFFERED), Some(2));
        assert_eq!(choose(Some("application/json;q=x"), &OFFERED), None);
    }
}
