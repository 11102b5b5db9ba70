"""Learning from practice (the paper's section of that name): a Q function on every stored
experience, indexed by the query, scales that experience's distance in primitive selection and
subgoal generation alike; Q is learned by the paper's modified Q-learning (Eq. 5 and 6) from a
reward summed at the end of each primitive.

- `config`: the learner's settings; `errors.PracticeError`; `scaling`: Eq. 3 and 4; `reward`: the reward terms;
- `q_tables`: sparse local tables of 5^6 cells; `q_lwpr`: one LWPR model per experience;
- `learner.PracticeLearner`: attaches to a `PrimitiveAgent`, updates Q after every primitive;
- `checkpoint`: the learner's state as npz arrays + JSON, loaded back exactly.
"""
