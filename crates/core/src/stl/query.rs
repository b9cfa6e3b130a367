//! Questions about a formula's shape, answered without recursion.

use super::ast::Formula;

fn operands(f: &Formula) -> [Option<&Formula>; 2] {
    match f {
        Formula::True | Formula::False | Formula::Pred { .. } => [None, None],
        Formula::Not(a) | Formula::Always(_, a) | Formula::Eventually(_, a) => [Some(a), None],
        Formula::And(a, b)
        | Formula::Or(a, b)
        | Formula::Implies(a, b)
        | Formula::Until(_, a, b) => [Some(a), Some(b)],
    }
}

impl Formula {
    /// The distinct variables the formula reads, sorted.
    pub fn variables(&self) -> Vec<&str> {
        let mut out = Vec::new();
        let mut stack = vec![self];
        while let Some(f) = stack.pop() {
            if let Formula::Pred { var, .. } = f {
                out.push(var.as_str());
            }
            stack.extend(operands(f).into_iter().flatten());
        }
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The number of nodes on the longest root-to-leaf path (a predicate has depth 1).
    pub fn depth(&self) -> usize {
        let mut max = 0;
        let mut stack = vec![(self, 1usize)];
        while let Some((f, d)) = stack.pop() {
            max = max.max(d);
            stack.extend(operands(f).into_iter().flatten().map(|c| (c, d + 1)));
        }
        max
    }
}

#[cfg(test)]
mod tests {
    use crate::stl::parse::parse;

    #[test]
    fn variables_and_depth() {
        let f = parse("G[0,1] (y > 0 & x < 1) U !(y == 2)").unwrap();
        assert_eq!(f.variables(), vec!["x", "y"]);
        assert_eq!(f.depth(), 4);
        assert_eq!(parse("true").unwrap().variables(), Vec::<&str>::new());
        assert_eq!(parse("true").unwrap().depth(), 1);
    }
}
