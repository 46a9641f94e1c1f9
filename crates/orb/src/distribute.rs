//! ORB-SLAM2's quadtree ("octree") distribution: split the detection area into nodes until
//! there are as many nodes as wanted features, then keep the strongest corner of each node.
//! It spreads the features evenly even where FAST fires densely.

/// A FAST corner in the coordinates of the detection area (relative to its top-left corner).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Corner {
    pub x: f32,
    pub y: f32,
    pub response: f32,
}

#[derive(Debug, Clone)]
struct Node {
    /// Upper-left and lower-right corners (integer, as ORB-SLAM2's `cv::Point2i`).
    ul: (i32, i32),
    br: (i32, i32),
    /// The node's corners: `Tree::keys[start..end]`, in the order ORB-SLAM2's vector has them.
    start: usize,
    end: usize,
    /// Position in ORB-SLAM2's `std::list`: nodes pushed to the front get ever smaller keys.
    order: i64,
    alive: bool,
}

impl Node {
    fn len(&self) -> usize {
        self.end - self.start
    }

    fn leaf(&self) -> bool {
        self.len() == 1
    }
}

/// The node list with `std::list` ordering (`push_front`, erase) kept as sort keys; all corners
/// live in one array, each node owning a range of it (a split reorders its parent's range).
struct Tree {
    nodes: Vec<Node>,
    keys: Vec<Corner>,
    /// Scratch of a split: the quadrant of each corner of the node, then the reordered corners.
    quadrants: Vec<u8>,
    scratch: Vec<Corner>,
    front: i64,
    alive: usize,
}

impl Tree {
    fn push_front(&mut self, mut node: Node) -> usize {
        self.front -= 1;
        node.order = self.front;
        self.nodes.push(node);
        self.alive += 1;
        self.nodes.len() - 1
    }

    fn erase(&mut self, id: usize) {
        self.nodes[id].alive = false;
        self.alive -= 1;
    }

    /// Replaces node `id` by its non-empty children (ORB-SLAM2's `ExtractorNode::DivideNode`:
    /// four children split at the rounded-up middle, pushed to the front in order n1..n4, each
    /// keeping its corners in their order); returns the ids of the children with more than one
    /// corner.
    fn split(&mut self, id: usize, expandable: &mut Vec<usize>) {
        let parent = self.nodes[id].clone();
        let half_x = ((parent.br.0 - parent.ul.0) as f32 / 2.0).ceil() as i32;
        let half_y = ((parent.br.1 - parent.ul.1) as f32 / 2.0).ceil() as i32;
        let (mx, my) = (parent.ul.0 + half_x, parent.ul.1 + half_y);
        // a stable partition of the parent's corners by quadrant
        let keys = &mut self.keys[parent.start..parent.end];
        self.quadrants.clear();
        let mut count = [0usize; 4];
        for k in keys.iter() {
            let q = usize::from(k.x >= mx as f32) + 2 * usize::from(k.y >= my as f32);
            self.quadrants.push(q as u8);
            count[q] += 1;
        }
        let mut next = [
            0,
            count[0],
            count[0] + count[1],
            count[0] + count[1] + count[2],
        ];
        let first = next;
        self.scratch.clear();
        self.scratch.resize(keys.len(), keys[0]);
        for (k, &q) in keys.iter().zip(&self.quadrants) {
            self.scratch[next[usize::from(q)]] = *k;
            next[usize::from(q)] += 1;
        }
        keys.copy_from_slice(&self.scratch);
        let bounds = [
            (parent.ul, (mx, my)),
            ((mx, parent.ul.1), (parent.br.0, my)),
            ((parent.ul.0, my), (mx, parent.br.1)),
            ((mx, my), parent.br),
        ];
        for (q, (ul, br)) in bounds.into_iter().enumerate() {
            if count[q] == 0 {
                continue;
            }
            let start = parent.start + first[q];
            let cid = self.push_front(Node {
                ul,
                br,
                start,
                end: start + count[q],
                order: 0,
                alive: true,
            });
            if count[q] > 1 {
                expandable.push(cid);
            }
        }
        self.erase(id);
    }

    fn alive_in_order(&self) -> Vec<usize> {
        let mut ids: Vec<usize> = (0..self.nodes.len())
            .filter(|&i| self.nodes[i].alive)
            .collect();
        ids.sort_by_key(|&i| self.nodes[i].order);
        ids
    }
}

/// Distributes `corners` (inside `[0, width] x [0, height]`) over about `n` quadtree nodes and
/// returns the strongest corner of each node (the first one on ties), in ORB-SLAM2's order.
///
/// ORB-SLAM2 sorts the nodes to split by `(size, address)`; addresses are not reproducible,
/// so among nodes of equal size the one created last is split first (what increasing
/// allocation addresses would give).
pub(crate) fn distribute(corners: Vec<Corner>, width: i32, height: i32, n: usize) -> Vec<Corner> {
    if corners.is_empty() || n == 0 || width <= 0 || height <= 0 {
        return Vec::new();
    }
    let n_ini = ((width as f32 / height as f32).round() as usize).max(1);
    let hx = width as f32 / n_ini as f32;
    // the initial nodes' corners, node by node, each in input order
    let column = |c: &Corner| ((c.x / hx) as usize).min(n_ini - 1);
    let mut count = vec![0usize; n_ini + 1];
    for c in &corners {
        count[column(c) + 1] += 1;
    }
    for i in 0..n_ini {
        count[i + 1] += count[i];
    }
    let mut next = count.clone();
    let mut keys = vec![corners[0]; corners.len()];
    for c in &corners {
        let i = column(c);
        keys[next[i]] = *c;
        next[i] += 1;
    }
    let mut tree = Tree {
        nodes: (0..n_ini)
            .map(|i| Node {
                ul: ((hx * i as f32) as i32, 0),
                br: ((hx * (i + 1) as f32) as i32, height),
                start: count[i],
                end: count[i + 1],
                order: i as i64,
                alive: true,
            })
            .collect(),
        keys,
        quadrants: Vec::new(),
        scratch: Vec::new(),
        front: 0,
        alive: n_ini,
    };
    tree.nodes.reserve(4 * n);
    for i in 0..n_ini {
        if tree.nodes[i].len() == 0 {
            tree.erase(i);
        }
    }

    loop {
        let prev = tree.alive;
        let mut expandable = Vec::new();
        for id in tree.alive_in_order() {
            if !tree.nodes[id].leaf() {
                tree.split(id, &mut expandable);
            }
        }
        if tree.alive >= n || tree.alive == prev {
            break;
        }
        if tree.alive + expandable.len() * 3 > n {
            // Close to the target: split the most populated nodes first, stop at n.
            loop {
                let prev = tree.alive;
                let mut to_split = std::mem::take(&mut expandable);
                to_split.sort_by_key(|&id| tree.nodes[id].len());
                for &id in to_split.iter().rev() {
                    tree.split(id, &mut expandable);
                    if tree.alive >= n {
                        break;
                    }
                }
                if tree.alive >= n || tree.alive == prev {
                    break;
                }
            }
            break;
        }
    }

    tree.alive_in_order()
        .into_iter()
        .map(|id| {
            let node = &tree.nodes[id];
            let keys = &tree.keys[node.start..node.end];
            let mut best = keys[0];
            for k in &keys[1..] {
                if k.response > best.response {
                    best = *k;
                }
            }
            best
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_corners(nx: usize, ny: usize, spacing: f32) -> Vec<Corner> {
        let mut v = Vec::new();
        for j in 0..ny {
            for i in 0..nx {
                v.push(Corner {
                    x: i as f32 * spacing + 0.5,
                    y: j as f32 * spacing + 0.5,
                    response: ((i * 7 + j * 13) % 31) as f32,
                });
            }
        }
        v
    }

    #[test]
    fn keeps_everything_when_fewer_than_wanted() {
        let c = grid_corners(5, 4, 10.0);
        let out = distribute(c.clone(), 50, 40, 100);
        assert_eq!(out.len(), c.len());
    }

    #[test]
    fn reaches_the_target_and_keeps_strongest_of_a_cluster() {
        let mut c = grid_corners(40, 30, 5.0);
        let out = distribute(c.clone(), 200, 150, 100);
        assert!(out.len() >= 100 && out.len() < 100 + 4, "{}", out.len());
        // a cluster of 3 corners within one pixel: only the strongest survives
        c = vec![
            Corner {
                x: 10.0,
                y: 10.0,
                response: 1.0,
            },
            Corner {
                x: 10.5,
                y: 10.0,
                response: 5.0,
            },
            Corner {
                x: 10.0,
                y: 10.5,
                response: 3.0,
            },
            Corner {
                x: 90.0,
                y: 70.0,
                response: 2.0,
            },
        ];
        let out = distribute(c, 100, 80, 2);
        assert_eq!(out.len(), 2);
        assert!(out.iter().any(|k| k.response == 5.0));
        assert!(out.iter().any(|k| k.response == 2.0));
    }

    #[test]
    fn empty_input_gives_empty_output() {
        assert!(distribute(Vec::new(), 100, 100, 10).is_empty());
        assert!(distribute(grid_corners(2, 2, 1.0), 0, 10, 10).is_empty());
        assert!(distribute(grid_corners(2, 2, 1.0), 10, 10, 0).is_empty());
    }
}
