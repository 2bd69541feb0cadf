//! What the runner reads from the shader itself, through naga's IR of [`crate::shader_source`],
//! instead of keeping a second copy by hand:
//!
//! - its **bindings** (number, variable name, uniform / read-only / read-write storage), from
//!   which the bind group layout is built and each buffer is bound by the variable's name;
//! - the **loop iterations of one step** outside the data-dependent terrain walks: every loop
//!   `for (var i = 0u; i < K; i++)` of a constant bound `K` is counted `K · (1 + what its body
//!   runs)`, through every call, as if nothing were unrolled (an upper bound). The entry point's
//!   one data-dependent loop is the step loop; other data-dependent loops (the terrain walks,
//!   bounded separately by [`crate::runner`]'s terrain term) may hold no loop or call, or the
//!   count refuses the shader.
//!
//! On Mesa's llvmpipe an invocation's loops all end, silently, after 65,535 iterations in all;
//! the runner sizes its dispatches with this count, so it must not undercount.

use std::collections::{BTreeSet, HashMap};

use naga::{
    AddressSpace, BinaryOperator, Block, Expression, Function, Handle, Literal, Module, Statement,
    StorageAccess, UnaryOperator,
};

/// How a binding is accessed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BindingKind {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    ReadOnly,
    /// `var<storage, read_write>`.
    ReadWrite,
}

/// One `@group(0) @binding(n)` variable of the shader.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Binding {
    /// The binding number.
    pub binding: u32,
    /// The variable's name in the WGSL.
    pub name: String,
    /// Its access.
    pub kind: BindingKind,
}

/// The facts of the shader.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShaderFacts {
    /// Every binding, in binding order.
    pub bindings: Vec<Binding>,
    /// Loop iterations of one step outside the terrain walks, the step loop's own included.
    pub fixed_loop_iterations_per_step: u64,
    /// The functions that hold data-dependent loops (besides the entry point's step loop).
    pub data_dependent: BTreeSet<String>,
}

/// Parses `source` and reads its facts; the entry point is `entry`.
pub fn shader_facts(source: &str, entry: &str) -> Result<ShaderFacts, String> {
    let module = naga::front::wgsl::parse_str(source).map_err(|e| e.emit_to_string(source))?;
    let bindings = bindings(&module)?;
    let ep = module
        .entry_points
        .iter()
        .find(|e| e.name == entry)
        .ok_or_else(|| format!("the shader has no entry point {entry:?}"))?;
    let mut w = Walker {
        module: &module,
        memo: HashMap::new(),
        data_dependent: BTreeSet::new(),
    };
    let per_step = w.step_loop(&ep.function, entry)?;
    Ok(ShaderFacts {
        bindings,
        fixed_loop_iterations_per_step: per_step,
        data_dependent: w.data_dependent,
    })
}

fn bindings(module: &Module) -> Result<Vec<Binding>, String> {
    let mut out = Vec::new();
    for (_, g) in module.global_variables.iter() {
        let Some(rb) = &g.binding else { continue };
        let name = g.name.clone().unwrap_or_default();
        if rb.group != 0 {
            return Err(format!(
                "binding {name} is in group {}; the runner binds group 0 only",
                rb.group
            ));
        }
        let kind = match g.space {
            AddressSpace::Uniform => BindingKind::Uniform,
            AddressSpace::Storage { access } if access.contains(StorageAccess::STORE) => {
                BindingKind::ReadWrite
            }
            AddressSpace::Storage { .. } => BindingKind::ReadOnly,
            other => return Err(format!("binding {name} is in address space {other:?}")),
        };
        out.push(Binding {
            binding: rb.binding,
            name,
            kind,
        });
    }
    out.sort_by_key(|b| b.binding);
    Ok(out)
}

struct Walker<'m> {
    module: &'m Module,
    memo: HashMap<Handle<Function>, u64>,
    data_dependent: BTreeSet<String>,
}

impl Walker<'_> {
    /// The entry point's step loop: 1 + what its body runs, per step. Nothing else of the
    /// entry point may loop.
    fn step_loop(&mut self, f: &Function, name: &str) -> Result<u64, String> {
        let mut found = None;
        for st in f.body.iter() {
            if let Statement::Loop {
                body, continuing, ..
            } = st
            {
                if trip_count(self.module, f, body, continuing).is_some() || found.is_some() {
                    return Err(format!(
                        "{name}: expected one loop, the data-dependent step loop, and no other"
                    ));
                }
                found = Some((body, continuing));
            } else if self.statement(f, name, st)? > 0 {
                return Err(format!("{name}: a loop outside the step loop"));
            }
        }
        let (body, continuing) = found.ok_or_else(|| format!("{name}: no step loop"))?;
        Ok(1 + self.block(f, name, body)? + self.block(f, name, continuing)?)
    }

    fn function(&mut self, h: Handle<Function>) -> Result<u64, String> {
        if let Some(&n) = self.memo.get(&h) {
            return Ok(n);
        }
        let f = &self.module.functions[h];
        let name = f.name.clone().unwrap_or_else(|| format!("{h:?}"));
        let n = self.block(f, &name, &f.body)?;
        self.memo.insert(h, n);
        Ok(n)
    }

    fn block(&mut self, f: &Function, name: &str, b: &Block) -> Result<u64, String> {
        let mut total = 0;
        for st in b.iter() {
            total += self.statement(f, name, st)?;
        }
        Ok(total)
    }

    fn statement(&mut self, f: &Function, name: &str, st: &Statement) -> Result<u64, String> {
        Ok(match st {
            Statement::Block(b) => self.block(f, name, b)?,
            // Both branches: an upper bound.
            Statement::If { accept, reject, .. } => {
                self.block(f, name, accept)? + self.block(f, name, reject)?
            }
            Statement::Switch { cases, .. } => {
                let mut n = 0;
                for c in cases {
                    n += self.block(f, name, &c.body)?;
                }
                n
            }
            Statement::Loop {
                body, continuing, ..
            } => {
                let inner = self.block(f, name, body)? + self.block(f, name, continuing)?;
                match trip_count(self.module, f, body, continuing) {
                    Some(k) => k * (1 + inner),
                    None if inner == 0 => {
                        self.data_dependent.insert(name.to_string());
                        0
                    }
                    None => {
                        return Err(format!(
                            "{name}: a data-dependent loop with loops inside; its iterations have no bound here"
                        ));
                    }
                }
            }
            Statement::Call { function, .. } => self.function(*function)?,
            _ => 0,
        })
    }
}

/// `K` of a loop `for (var i = 0u; i < K; i++)` with a constant `K`: the body opens with
/// `if i < K {} else { break; }` (or `if !(i < K) { break; }`) and the continuing block stores
/// to `i`. None for any other loop.
fn trip_count(module: &Module, f: &Function, body: &Block, continuing: &Block) -> Option<u64> {
    let first = body.iter().find(|s| !matches!(s, Statement::Emit(_)))?;
    let Statement::If {
        condition,
        accept,
        reject,
    } = first
    else {
        return None;
    };
    let is_break = |b: &Block| b.len() == 1 && matches!(b.iter().next(), Some(Statement::Break));
    let mut cond = *condition;
    if accept.is_empty() && is_break(reject) {
    } else if is_break(accept) && reject.is_empty() {
        let Expression::Unary {
            op: UnaryOperator::LogicalNot,
            expr,
        } = f.expressions[cond]
        else {
            return None;
        };
        cond = expr;
    } else {
        return None;
    }
    let Expression::Binary {
        op: BinaryOperator::Less,
        left,
        right,
    } = f.expressions[cond]
    else {
        return None;
    };
    let Expression::Load { pointer } = f.expressions[left] else {
        return None;
    };
    let Expression::LocalVariable(var) = f.expressions[pointer] else {
        return None;
    };
    let k = constant_u32(module, &f.expressions[right])?;
    // The counter moves on every iteration (i++ stores to it; it starts at 0u or more, so at most
    // K iterations run).
    let stores_counter = continuing.iter().any(|s| match s {
        Statement::Store { pointer, .. } => {
            matches!(f.expressions[*pointer], Expression::LocalVariable(v) if v == var)
        }
        _ => false,
    });
    stores_counter.then_some(u64::from(k))
}

fn constant_u32(module: &Module, e: &Expression) -> Option<u32> {
    match e {
        Expression::Literal(Literal::U32(k)) => Some(*k),
        Expression::Constant(h) => constant_u32(
            module,
            &module.global_expressions[module.constants[*h].init],
        ),
        _ => None,
    }
}
