//! The Pareto front of (time, error) points: the settings no other setting beats on both.

/// Indices of the points on the Pareto front of `(cost, error)` pairs (both to be minimized),
/// sorted by increasing cost. A point is on the front when no other point has cost and error both at
/// most its own and one of them smaller. Points with a non-finite or negative coordinate are ignored;
/// of exact duplicates the first is kept.
#[must_use]
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| {
            let (c, e) = points[i];
            c.is_finite() && e.is_finite() && c >= 0.0 && e >= 0.0
        })
        .collect();
    // By cost, then error, then index: a sweep keeps each point whose error beats all cheaper ones.
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
            .then(a.cmp(&b))
    });
    let mut front = Vec::new();
    let mut best = f64::INFINITY;
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_only_undominated_points() {
        let pts = [
            (1.0, 0.5),  // 0: front (cheapest)
            (2.0, 0.6),  // 1: dominated by 0
            (3.0, 0.1),  // 2: front
            (3.0, 0.2),  // 3: dominated by 2 (same cost, worse error)
            (10.0, 0.1), // 4: dominated by 2 (same error, more cost)
            (20.0, 0.01),
            (f64::NAN, 0.0),
        ];
        assert_eq!(pareto_front(&pts), vec![0, 2, 5]);
    }

    #[test]
    fn duplicates_and_empty() {
        assert!(pareto_front(&[]).is_empty());
        assert_eq!(pareto_front(&[(1.0, 1.0), (1.0, 1.0)]), vec![0]);
    }
}
