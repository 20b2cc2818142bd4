//! Evaluation order of the row sums: a balanced pairwise tree.
//!
//! A row of `predict` adds up to `m + 3` terms. Summed left to right, every addition waits
//! for the one before it, and the chain from one step's state to the next is `k - 1`
//! additions long; as a balanced tree it is `ceil(log2 k)`. Both generators print the same
//! tree, so the Rust and C code round identically. The left operand of `+` needs no
//! parentheses (`+` is left-associative), the right one does when it is a sum:
//! `a + b + (c + d)` is `(a + b) + (c + d)`.

use proc_macro2::TokenStream;
use quote::quote;

/// A sum tree over terms `T`.
pub enum Sum<T> {
    /// one term
    Leaf(T),
    /// `left + right`
    Add(Box<Sum<T>>, Box<Sum<T>>),
}

/// The balanced tree of `terms` (adjacent pairs, level by level), `None` if empty.
pub fn pairwise<T>(terms: Vec<T>) -> Option<Sum<T>> {
    let mut level: Vec<Sum<T>> = terms.into_iter().map(Sum::Leaf).collect();
    while level.len() > 1 {
        let mut next = Vec::with_capacity(level.len().div_ceil(2));
        let mut it = level.into_iter();
        while let Some(a) = it.next() {
            next.push(match it.next() {
                Some(b) => Sum::Add(Box::new(a), Box::new(b)),
                None => a,
            });
        }
        level = next;
    }
    level.pop()
}

impl Sum<TokenStream> {
    /// As Rust tokens.
    pub fn tokens(self) -> TokenStream {
        match self {
            Sum::Leaf(t) => t,
            Sum::Add(a, b) => {
                let a = a.tokens();
                match *b {
                    Sum::Leaf(t) => quote! { #a + #t },
                    b => {
                        let b = b.tokens();
                        quote! { #a + (#b) }
                    }
                }
            }
        }
    }
}

impl Sum<String> {
    /// As C (or Rust) text.
    pub fn text(self) -> String {
        match self {
            Sum::Leaf(t) => t,
            Sum::Add(a, b) => {
                let a = a.text();
                match *b {
                    Sum::Leaf(t) => format!("{a} + {t}"),
                    b => format!("{a} + ({})", b.text()),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_trees() {
        let s = |n: usize| {
            pairwise((0..n).map(|i| format!("t{i}")).collect())
                .map(Sum::text)
                .unwrap_or_default()
        };
        assert_eq!(s(0), "");
        assert_eq!(s(1), "t0");
        assert_eq!(s(2), "t0 + t1");
        assert_eq!(s(3), "t0 + t1 + t2");
        assert_eq!(s(4), "t0 + t1 + (t2 + t3)");
        assert_eq!(s(7), "t0 + t1 + (t2 + t3) + (t4 + t5 + t6)");
        assert_eq!(s(8), "t0 + t1 + (t2 + t3) + (t4 + t5 + (t6 + t7))");
    }
}
