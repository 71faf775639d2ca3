% attachplan: the fixed part of the plan encoding.
%
% The generated part (attachplan/asp/compile.py) adds, per task:
%   base:     type(K,O)  init(F)  static(F)  mode(seq|par)  mode(idle)  cdom(X)  cdoms(X)  chk(X) (pre facts)
%   state(t): always constraints at state t, need(X,t,a)
%   step(t):  poss(A,t) (preconditions in state t-1), add(F,t), del(F,t) (sequential) or
%             addby(F,A,t), delby(F,A,t) (parallel),
%             need(X,t-1,p), reads(A,F,t) (parallel only)
%   check(t): goal(t), need(X,t,g)
% State t is the state after t actions; action occurrences at step t lead from
% state t-1 to state t.  Check atoms: chk(X) for pure checks (step-independent),
% chks(X,T) for state-dependent checks in state T.  Check atoms of levels int,
% filt and repl are free choices (optimistic in both polarities); at int a
% propagator fixes each needed one to its real value.

#program base.
holds(F,0) :- init(F).
{ chk(X) } :- cdom(X).
#project occurs/2.
#show occurs/2.

#program state(t).
{ chks(X,t) } :- cdoms(X).

#program step(t).
{ occurs(A,t) } :- poss(A,t).
:- mode(seq), not mode(idle), #count{ A : occurs(A,t) } != 1.
:- mode(par), not mode(idle), #count{ A : occurs(A,t) } = 0.
% mode(idle) (the satisficing mode, attachplan/asp/satisficing.py): a step may be empty, and then the
% frame axioms keep the state, so a plan of length h is also a plan at every larger horizon.
:- mode(seq), mode(idle), #count{ A : occurs(A,t) } > 1.
add(F,t) :- addby(F,A,t).
del(F,t) :- delby(F,A,t).
holds(F,t) :- add(F,t).
holds(F,t) :- holds(F,t-1), not del(F,t).
% forall-step parallelism: no action of a step changes what another one reads,
% and no two actions of a step disagree on an effect.
:- mode(par), not mode(linear), addby(F,A,t), delby(F,B,t), A != B.
:- mode(par), not mode(linear), not mode(exists), addby(F,A,t), reads(B,F,t), A != B.
:- mode(par), not mode(linear), not mode(exists), delby(F,A,t), reads(B,F,t), A != B.
% mode(exists) (the satisficing mode): exists-step parallelism in the fixed order of the action terms
% (Rintanen, Heljanko, Niemela 2006): an action may change what an action earlier in that order reads
% (that one has run), never what a later one reads, so the step's actions, run in that order, each see
% the state before the step.
:- mode(par), not mode(linear), mode(exists), addby(F,A,t), reads(B,F,t), A < B.
:- mode(par), not mode(linear), mode(exists), delby(F,A,t), reads(B,F,t), A < B.
% mode(linear) (the satisficing mode, attachplan/asp/satisficing.py): the same constraints, grounded in
% size linear in the actions of a fluent instead of their pairs (millions of rules on nomystery p02).
% With some adder and some deleter (or some changer and some reader) of F, a pair of two different
% actions exists exactly when the union of those actions has two elements.
readby(F,t) :- mode(par), mode(linear), reads(_,F,t).
:- mode(par), mode(linear), add(F,t), del(F,t), #count{ A : addby(F,A,t) ; A : delby(F,A,t) } > 1.
:- mode(par), mode(linear), add(F,t), readby(F,t),
   #count{ A : addby(F,A,t) ; A : delby(F,A,t) ; A : reads(A,F,t) } > 1.
:- mode(par), mode(linear), del(F,t), readby(F,t),
   #count{ A : addby(F,A,t) ; A : delby(F,A,t) ; A : reads(A,F,t) } > 1.

#program check(t).
#external query(t).
:- query(t), not goal(t).
