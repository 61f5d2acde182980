//! The observation edges of the arena trees: singly linked lists of (observation, child).

/// The "no index" marker of the arena trees' `u32` links.
pub const NO_INDEX: u32 = u32::MAX;

/// An observation edge of an arena tree: the history node after an action node and
/// `observation`, and the next edge of the same action node (a singly linked list, `NO_INDEX`
/// at the end).
#[derive(Debug, Clone)]
pub struct Edge<O> {
    pub observation: O,
    pub child: u32,
    pub next: u32,
}

/// The child reached by `observation` in the edge list that starts at `head`.
#[inline]
pub fn find_edge<O: Eq>(edges: &[Edge<O>], head: u32, observation: &O) -> Option<u32> {
    let mut e = head;
    while e != NO_INDEX {
        let edge = &edges[e as usize];
        if edge.observation == *observation {
            return Some(edge.child);
        }
        e = edge.next;
    }
    None
}

/// [`find_edge`] that moves the edge found to the front of its list (`head` is the list's head,
/// updated), so that frequent observations are found after few comparisons: with many
/// observations per action (the UAV model's), the scan is most of a tree step's cost otherwise.
#[inline]
pub fn find_edge_to_front<O: Eq>(edges: &mut [Edge<O>], head: &mut u32, observation: &O) -> Option<u32> {
    let mut prev = NO_INDEX;
    let mut e = *head;
    while e != NO_INDEX {
        let edge = &edges[e as usize];
        if edge.observation == *observation {
            let child = edge.child;
            if prev != NO_INDEX {
                let next = edge.next;
                edges[prev as usize].next = next;
                edges[e as usize].next = *head;
                *head = e;
            }
            return Some(child);
        }
        prev = e;
        e = edge.next;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_are_found_and_moved_to_the_front() {
        // List 2 → 1 → 0 with observations 'c', 'b', 'a'.
        let mut edges: Vec<Edge<char>> = vec![
            Edge { observation: 'a', child: 10, next: NO_INDEX },
            Edge { observation: 'b', child: 11, next: 0 },
            Edge { observation: 'c', child: 12, next: 1 },
        ];
        let mut head = 2;
        assert_eq!(find_edge(&edges, head, &'a'), Some(10));
        assert_eq!(find_edge_to_front(&mut edges, &mut head, &'a'), Some(10));
        assert_eq!(head, 0);
        let order = |edges: &[Edge<char>], head: u32| {
            let mut out = Vec::new();
            let mut e = head;
            while e != NO_INDEX {
                out.push(edges[e as usize].observation);
                e = edges[e as usize].next;
            }
            out
        };
        assert_eq!(order(&edges, head), vec!['a', 'c', 'b']);
        assert_eq!(find_edge_to_front(&mut edges, &mut head, &'a'), Some(10));
        assert_eq!(find_edge_to_front(&mut edges, &mut head, &'z'), None);
        assert_eq!(order(&edges, head), vec!['a', 'c', 'b']);
        assert_eq!(find_edge_to_front(&mut edges, &mut head, &'b'), Some(11));
        assert_eq!(order(&edges, head), vec!['b', 'a', 'c']);
    }
}
