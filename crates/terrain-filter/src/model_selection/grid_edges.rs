//! A grid search whose choice lies on the edge of its grid (issue 12: γ = 0.01,
//! the lowest γ of the default SVM grid, in all five folds of one data set)
//! has not found an optimum: the best value may lie outside. Training reports
//! every such coordinate.

use serde::{Deserialize, Serialize};

/// One coordinate of the chosen grid point that is the lowest or highest value
/// of that coordinate in the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridEdge {
    /// The hyper-parameter (`C`, `gamma`, `k` …).
    pub parameter: String,
    /// The chosen value.
    pub value: f64,
    /// `"lowest"` or `"highest"`.
    pub side: String,
}

impl std::fmt::Display for GridEdge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} = {} is the {} value of the grid",
            self.parameter, self.value, self.side
        )
    }
}

/// The edges of `coordinates[best]` among all `coordinates` (one list of
/// named numeric coordinates per grid point). A coordinate with fewer than
/// three distinct values in the grid has no interior and is not reported.
pub fn grid_edges(coordinates: &[Vec<(&'static str, f64)>], best: usize) -> Vec<GridEdge> {
    let Some(chosen) = coordinates.get(best) else {
        return vec![];
    };
    let mut out = vec![];
    for &(name, value) in chosen {
        let mut values: Vec<f64> = coordinates
            .iter()
            .flat_map(|c| c.iter().filter(|(n, _)| *n == name).map(|(_, v)| *v))
            .collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        if values.len() < 3 {
            continue;
        }
        let side = if value <= values[0] {
            "lowest"
        } else if value >= values[values.len() - 1] {
            "highest"
        } else {
            continue;
        };
        out.push(GridEdge {
            parameter: name.to_string(),
            value,
            side: side.to_string(),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_only_edge_coordinates_of_axes_with_an_interior() {
        let grid: Vec<Vec<(&str, f64)>> = [0.01, 0.1, 1.0]
            .iter()
            .flat_map(|&g| [1.0, 10.0].map(|c| vec![("C", c), ("gamma", g)]))
            .collect();
        // gamma = 0.01, C = 10: gamma on the low edge; C has only two values.
        let e = grid_edges(&grid, 1);
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].parameter, "gamma");
        assert_eq!(e[0].side, "lowest");
        assert_eq!(
            e[0].to_string(),
            "gamma = 0.01 is the lowest value of the grid"
        );
        // gamma = 0.1: interior.
        assert!(grid_edges(&grid, 2).is_empty());
        assert_eq!(grid_edges(&grid, 5)[0].side, "highest");
        assert!(grid_edges(&grid, 99).is_empty());
    }
}
